# RND on PPO on FetchSlide's sparse target reward at CPU scale: the settings of ppo_cpu.yaml, so the two
# compare on the same budget. Changes from rnd.yaml, all for wall time only: ppo.total_steps 64M -> 614,400
# per seed, run.seeds 1 -> 2, run.chunk_iterations 50 -> 25, run.checkpoint_every 1 -> 4.
method: rnd
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [256, 256, 256]
  activation: tanh
  shared: true
ppo:
  total_steps: 614_400
  num_envs: 32
  unroll_length: 32
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.98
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
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
