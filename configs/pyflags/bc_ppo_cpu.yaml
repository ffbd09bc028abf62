# Behaviour cloning on recorded demonstrations, then PPO: the act-only baseline ("BC then PPO" in
# `jaxphase reproduce pyflags-temporal`, docs/results.md "What the curriculum adds"). The demonstrator plays
# 64 episodes (65,536 steps, eps 0.2 and jitter 0.1, as TP's demonstrator acts), the policy clones its
# recorded actions and the critic regresses on their returns (3,000 steps each, `jaxphase.pretrain`), then
# PPO trains on the game's reward for the same 4M steps as every row. No rule is queried after recording.
# ppo_temporal_cpu.yaml plus the reward: demonstration keys and a pretrain: block.
base: ppo_cpu.yaml
env:
  horizon: 1024
  opponent_noise: 0.2
ppo:
  total_steps: 4_000_000
reward:                   # only the demonstrations' keys are read by method ppo
  demo_episodes: 64
  demo_noise: 0.2
  demo_jitter: 0.1
pretrain:
  bc_steps: 3000
  value_steps: 3000
run:
  seeds: 4
  chunk_iterations: 20
