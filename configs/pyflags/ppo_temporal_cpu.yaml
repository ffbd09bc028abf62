# Plain PPO on the protocol of the temporal-phasing CPU runs (the baseline curve of `jaxphase reproduce
# pyflags-temporal --scale cpu`): same env (horizon 1024, red = the 0.2-noisy rule player), network, batch
# and steps as temporal_cpu.yaml; PPO values from Table A.5: lambda 0.95, clipping 0.2 (lr as temporal_cpu.yaml,
# 0.0003, which is also Table A.5's).
base: ppo_cpu.yaml
env:
  horizon: 1024
  opponent_noise: 0.2
ppo:
  total_steps: 4_000_000
run:
  seeds: 4
  chunk_iterations: 20
