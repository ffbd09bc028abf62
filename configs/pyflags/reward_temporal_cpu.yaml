# Reward phasing V1 on the protocol of the temporal-phasing CPU runs: row "RP V1" of
# `jaxphase reproduce pyflags-temporal --rows "RP V1,PPO"` (docs/results.md, "Reward phasing on PyFlags"), a
# cell of the matrix the paper left empty (it phases PyFlags by time only). reward_cpu.yaml, with the budget and
# the demonstrations of the curriculum table's rows:
#   ppo.total_steps 6,000,000 -> 4,000,000 (as temporal_cpu.yaml and ppo_temporal_cpu.yaml)
#   reward.update_every 60 -> 40 (beta 1 after 800 of 976 updates: the same 82% of the run)
#   reward.demo_episodes 50 -> 64, demo_noise 0 -> 0.2, demo_jitter -> 0.1: the discriminator's demonstrations
#     are recorded episodes of the table's demonstrator (the 0.2-noisy rule player), as bc_ppo_cpu.yaml's BC
# Needs only recorded demonstrations (act-only); nothing else changes (the discriminator, alpha 0.05, PPO).
base: reward_cpu.yaml
ppo:
  total_steps: 4_000_000
reward:
  update_every: 40
  demo_episodes: 64
  demo_noise: 0.2
  demo_jitter: 0.1
