# Plain PPO on the protocol of the temporal-phasing CPU runs (the baseline curve of `jaxphase reproduce
# pyflags-temporal --scale cpu`): same env (horizon 1024, red = the 0.2-noisy rule player), network, batch
# and steps as temporal_cpu.yaml; PPO values from Table A.5: lambda 0.95, clipping 0.2 (lr as temporal_cpu.yaml,
# 0.0003, which is also Table A.5's).
method: ppo
env:
  name: pyflags
  horizon: 1024
  opponent_noise: 0.2
network:
  hidden: [128, 128]
  activation: tanh
  shared: true
ppo:
  total_steps: 4_000_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
