"""PPO: losses, rollout and the training iteration, as small pure functions (Brax's PPO layout)."""
