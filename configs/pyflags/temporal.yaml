# Temporal phasing V1 ("random step") on PyFlags, the paper's setting: the appendix's V1 (at paper scale the
# presets stay appendix-faithful; the imitation term of the CPU presets was piloted at CPU scale only).
# Values from Table A.1 (temporal phasing PPO hyperparameters, PyFlags row): network (512, 512) tanh shared by actor and critic, gamma 0.99,
# lambda 0.94, lr 0.00003, clipping 0.3, ent_coef 0.005, batch_size 20480 (num_envs x unroll_length =
# 32 x 640), alpha 0.1. Appendix A.2: beta += alpha when the last 50 episodes scored >= 0, else re-train.
# Spec (shared/spec/phasing.md): beta_0 = 0, demonstrator noise eps 0.2, w_r from 1e-3 within [1e-6, 1e-2].
# Ours: demo_jitter 0.1 (the kept rule value gets N(0, 0.1^2) noise, so that the behaviour probability is a
# density and rho = pi / q an importance weight; docs/temporal_phasing.md).
# Not in the paper (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, total_steps, and
# env.opponent_noise 0.2: red is the same eps-noisy rule player as the demonstrator, so that the
# demonstrator's expected score is 0 by symmetry and "score >= 0" means "at least as good" (appendix A.2).
method: temporal
env:
  name: pyflags
  horizon: 20480
  opponent_noise: 0.2
network:
  hidden: [512, 512]
  activation: tanh
  shared: true
ppo:
  total_steps: 600_000_000
  num_envs: 32
  unroll_length: 640
  num_minibatches: 8
  update_epochs: 4
  gamma: 0.99
  gae_lambda: 0.94
  learning_rate: 0.00003
  clip_eps: 0.3
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
temporal:
  mixing: step
  demo_noise: 0.2
  demo_jitter: 0.1         # kept rule values get N(0, 0.1^2) noise: q is a density (docs/temporal_phasing.md)
  importance_sampling: true
  schedule: dynamic
  beta_init: 0.0
  alpha: 0.1
  window: 50
  threshold: 0.0
  w_r_init: 0.001
  w_r_min: 0.000001
  w_r_max: 0.01
  log_z: maximise          # - w_r log Z in the loss (guided policy search); the spec writes + (docs/temporal_phasing.md)
run:
  seed: 0
  seeds: 1
  chunk_iterations: 5
  checkpoint_every: 4
