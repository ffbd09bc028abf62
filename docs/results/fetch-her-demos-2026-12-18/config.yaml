method: her_demos
env:
  name: fetch-pick-and-place
  horizon: 50
  reload_steps: 100
  respawn_min: 100
  respawn_max: 200
  opponent_noise: 0.0
  map_file: default
  backend: auto
  reward_form: paper
  action_space: appendix
network:
  hidden:
  - 512
  - 512
  activation: tanh
  shared: true
  init_log_std: -0.5
ppo:
  total_steps: 1000000
  num_envs: 64
  unroll_length: 320
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true
  normalize_observations: true
temporal:
  mixing: step
  block_steps: 4
  demo_noise: 0.2
  demo_jitter: 0.0
  importance_sampling: true
  schedule: dynamic
  beta_init: 0.0
  alpha: 0.1
  window: 50
  threshold: 0.0
  fixed_interval: 1000
  w_r_init: 0.001
  w_r_min: 1.0e-06
  w_r_max: 0.01
  log_z: maximise
  beta_update: add
  free_first_window: false
  pass_bar: threshold
  demo_noise_mode: per_dim
  demo_q: density
  z_form: appendix
  reward_scale: 1.0
  w_r_adapt: true
  demo_loss: is
  imitation_coef: 0.1
  awr_temperature: 1.0
  awr_max_weight: 20.0
  bc_target: taken
  imitation_log_std: learned
  imitation_steps: demo
reward:
  variant: constant
  discriminator: airl
  irl_reward: softplus
  disc_hidden:
  - 128
  - 128
  disc_learning_rate: 0.0003
  disc_epochs: 1
  disc_minibatches: 4
  demo_episodes: 50
  demo_file: ''
  demo_noise: 0.0
  demo_jitter: 0.0
  alpha: 0.015
  update_every: 200
  late_phase: true
  late_beta: 0.75
  late_alpha: 0.001
  late_learning_rate: 7.0e-05
  late_ent_coef: 0.001
  w_init: 1.0
  disc_grad_penalty: 0.0
  disc_label_smoothing: 0.0
  disc_replay: 0
  disc_update: after_ppo
rnd:
  hidden:
  - 32
  - 32
  activation: tanh
  features: 16
  learning_rate: 0.0003
  update_proportion: 0.25
  ext_coef: 2.0
  int_coef: 1.0
  gamma_int: 0.99
  obs_clip: 5.0
pretrain:
  bc_steps: 0
  value_steps: 0
  batch_size: 1024
  learning_rate: 0.001
  log_std: -1.0
  holdout: 0.1
  dagger_rounds: 0
  dagger_episodes: 256
  dagger_steps: 1000
offpolicy:
  total_steps: 400000
  num_envs: 2
  updates: 40
  batch_size: 256
  buffer_size: 200000
  gamma: 0.98
  polyak: 0.95
  actor_learning_rate: 0.001
  critic_learning_rate: 0.001
  hidden:
  - 256
  - 256
  - 256
  activation: relu
  action_l2: 1.0
  noise_eps: 0.1
  random_eps: 0.1
  clip_return: true
  normalize_observations: true
  policy_delay: 2
  target_noise: 0.2
  target_noise_clip: 0.5
her:
  relabel: future
  k: 4
  demo_episodes: 100
  demo_batch_size: 32
  demo_noise: 0.0
  rl_coef: 0.001
  bc_coef: 0.0078
  q_filter: true
sail:
  demo_episodes: 50
  demo_buffer_size: 50000
  teacher_batch_size: 64
  demo_noise: 0.0
  disc_coef: 0.1
  disc_hidden:
  - 128
  - 128
  disc_learning_rate: 0.0003
  disc_steps: 5
run:
  seed: 0
  seeds: 2
  chunk_iterations: 50
  checkpoint_every: 4
  keep_checkpoints: 3
  eval_episodes: 8
