# Reward phasing V1 ("constant phasing") on FetchSlide at CPU scale: about 12 minutes for 2 seeds on 2 cores
# (MuJoCo C backend, ~2,000 env steps/s in all). Starts from reward.yaml (the paper's setting); every change is
# for wall time only:
#   ppo.total_steps 64M -> 614,400 per seed (600 PPO updates of 1024)
#   reward.update_every 200 -> 20 PPO updates, reward.alpha 0.015 -> 0.05 (beta 0.75 after 300 updates)
#   reward.late_alpha 0.001 -> 0.025 (beta 1 after 500 updates; the last 100 updates are the sparse task alone)
#   run.seeds 1 -> 2
# Unchanged: the network, gamma, lambda, lr, clipping, ent_coef, batch 1024, the discriminator, 50 demonstrations,
# the late-phase lr 0.00007 and ent_coef 0.001 from beta 0.75.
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
reward:
  variant: constant
  discriminator: airl
  disc_hidden: [128, 128]
  disc_learning_rate: 0.0003
  disc_epochs: 1
  disc_minibatches: 1
  demo_episodes: 50
  demo_noise: 0.0
  alpha: 0.05
  update_every: 20
  late_phase: true
  late_beta: 0.75
  late_alpha: 0.025
  late_learning_rate: 0.00007
  late_ent_coef: 0.001
run:
  seed: 0
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
