# Reward phasing V1 ("constant phasing") on PyFlags at CPU scale (a preset to try on 2 cores; the paper's
# result for reward phasing is on Fetch). Starts from reward.yaml; every change is for wall time only (as in
# temporal_cpu.yaml):
#   env.horizon 20480 -> 1024, network.hidden (512, 512) -> (128, 128)
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096), num_minibatches 8 -> 4
#   ppo.total_steps -> 6,000,000 per seed, reward.update_every 200 -> 60 (beta 1 after 1,200 of 1,464 updates)
#   run.seeds 1 -> 4
# Unchanged: gamma, lambda, lr, clipping, ent_coef, alpha 0.05, the discriminator, 50 demonstrations.
method: reward
env:
  name: pyflags
  horizon: 1024
  opponent_noise: 0.2
network:
  hidden: [128, 128]
  activation: tanh
  shared: true
ppo:
  total_steps: 6_000_000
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
  update_every: 60
  late_phase: false
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
