# Reward phasing V1 ("constant phasing") on PyFlags, the paper's setting.
# Table A.2 (reward phasing PPO, PyFlags row): network (512, 512) tanh shared by actor and critic, gamma 0.99,
# lambda 0.95, lr 0.0003, clipping 0.2, ent_coef 0.005, batch_size 20480 (num_envs x unroll_length = 32 x 640),
# alpha 0.05, 50 demonstrations. Table A.3 (discriminator): (128, 128) ReLU, lr 0.0003.
# Spec: AIRL state-only, beta += alpha every 200 PPO updates; the appendix's late-phase changes are for P&P and
# FS only (late_phase false). The target reward is the game's (captures), as in plain PPO on PyFlags.
# Not in the paper (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, disc_epochs,
# disc_minibatches, total_steps (beta reaches 1 after 20 x 200 = 4,000 updates = 82M steps), the
# demonstrator = the rule player itself (demo_noise 0), env.opponent_noise 0.2 (as the temporal presets).
method: reward
env:
  name: pyflags
  horizon: 20480
  opponent_noise: 0.2
network:
  hidden: [512, 512]
  activation: tanh
  shared: true
ppo:
  total_steps: 90_000_000
  num_envs: 32
  unroll_length: 640
  num_minibatches: 8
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
  update_every: 200
  late_phase: false
run:
  seed: 0
  seeds: 1
  chunk_iterations: 5
  checkpoint_every: 1
