"""The on-policy loop (`train.make_train`): rollout, GAE and PPO's SGD passes for every on-policy method, above
the PPO primitives (`jaxphase.ppo`: losses, rollout, the plain-PPO algorithm) that the methods import."""
