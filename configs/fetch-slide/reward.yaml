# Reward phasing V1 ("constant phasing") on FetchSlide, the paper's setting.
# Table A.2 (reward phasing PPO, P&P & FS row): network (256, 256, 256) tanh shared by actor and critic,
# gamma 0.98, lambda 0.95, lr 0.0003, clipping 0.2, ent_coef 0.005, batch_size 1024 (num_envs x
# unroll_length = 32 x 32), alpha 0.015, 50 demonstrations. Table A.3 (discriminator): (128, 128) ReLU, lr 0.0003.
# Appendix A.2: from 75% of phasing (beta >= 0.75) ent_coef 0.001, lr 0.00007, alpha 0.001.
# Spec (shared/spec/phasing.md): AIRL state-only, beta += alpha every 200 PPO updates, target reward 0/1 (paper form).
# Not in the paper (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, disc_epochs,
# disc_minibatches, total_steps (beta reaches 1 after 50 x 200 + 250 x 200 = 60,000 updates = 61.4M steps),
# the demonstrator = the rule player itself (demo_noise 0), observation normalisation.
method: reward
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
  total_steps: 64_000_000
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
reward:
  variant: constant
  discriminator: airl
  disc_hidden: [128, 128]
  disc_learning_rate: 0.0003
  disc_epochs: 1
  disc_minibatches: 1
  demo_episodes: 50
  demo_noise: 0.0
  alpha: 0.015
  update_every: 200
  late_phase: true
  late_beta: 0.75
  late_alpha: 0.001
  late_learning_rate: 0.00007
  late_ent_coef: 0.001
run:
  seed: 0
  seeds: 1
  chunk_iterations: 50
  checkpoint_every: 1
