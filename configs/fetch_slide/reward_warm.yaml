# The shared warm start and reward phasing V1 from it, on FetchSlide at the released run's scale
# (`jaxphase reproduce fetch-reward` pretrains once with `jaxphase pretrain` and starts RP V1, RP V2 and PPO from
# the same parameters with --init-from; `jaxphase train` on this file alone pretrains, then trains).
# = reward_authors.yaml (the authors' PPO, discriminator, w_init 0.25 and schedule) with:
#   ppo.normalize_observations true: the observation statistics start from the demonstrations' (pretrain)
#   pretrain: behaviour cloning (3,000 steps, log-std held and then set at -2) and value pretraining (3,000
#     steps) on the demonstrations, then 4 DAgger rounds of 128 episodes (the clone plays, the rule labels its
#     states, 1,500 more steps each). The same settings as pick-and-place's (piloted there, docs/results.md).
method: reward
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [256, 256, 256]
  activation: tanh
  shared: false
  init_log_std: 0.0
ppo:
  total_steps: 6_100_000
  num_envs: 32
  unroll_length: 32
  num_minibatches: 1
  update_epochs: 4
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.00007
  clip_eps: 0.2
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 10.0
  normalize_observations: true
reward:
  variant: constant
  discriminator: airl
  disc_hidden: [128, 128]
  disc_learning_rate: 0.00007
  disc_epochs: 4
  disc_minibatches: 1
  demo_episodes: 1024
  demo_noise: 0.0
  w_init: 0.25
  alpha: 0.015
  update_every: 200
  late_phase: true
  late_beta: 0.75
  late_alpha: 0.01
  late_learning_rate: 0.00007
  late_ent_coef: 0.001
pretrain:
  bc_steps: 3000
  value_steps: 3000
  batch_size: 1024
  learning_rate: 0.001
  log_std: -2.0
  holdout: 0.1
  dagger_rounds: 4
  dagger_episodes: 128
  dagger_steps: 1500
run:
  seed: 0
  seeds: 1
  chunk_iterations: 50
  checkpoint_every: 1
