# RND on PPO on the protocol of the temporal-phasing CPU runs (a baseline row of `jaxphase reproduce
# pyflags-temporal --scale cpu`): ppo_temporal_cpu.yaml (same env: horizon 1024, red = the 0.2-noisy rule
# player; network, batch and 4M steps as temporal_cpu.yaml) with method rnd and rnd.yaml's rnd section
# (Table A.5 and Burda et al.; docs/baselines.md).
method: rnd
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
rnd:
  hidden: [32, 32]
  activation: tanh
  features: 16
  learning_rate: 0.0003
  update_proportion: 0.25
  ext_coef: 2.0
  int_coef: 1.0
  gamma_int: 0.99
  obs_clip: 5.0
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
