# Temporal phasing V1 on PyFlags as the authors' released code runs it (../shared/spec/authors-code.md), at
# the paper's scale: their settings (one env of 20,480 steps per rollout, 10 minibatches x 3 epochs, lr 3e-5
# constant, clip 0.3, entropy 0.01, lambda 0.95, tanh (512, 512) shared, log-std starting at 0) and every
# behaviour of their code that differs from the appendix, each by its own key (see temporal_authors_cpu.yaml
# for the list). Not reproduced: the value loss clipped at eps, and their [-1, 1] Gaussian for speed and fire.
base: temporal.yaml
network:
  init_log_std: 0.0
ppo:
  num_envs: 1
  unroll_length: 20480
  num_minibatches: 10
  update_epochs: 3
  gae_lambda: 0.95
  ent_coef: 0.01
temporal:
  demo_jitter: 0.0
  log_z: minimise
  beta_update: double
  free_first_window: true
  pass_bar: running_mean
  demo_noise_mode: per_step
  demo_q: constant
  z_form: authors
  reward_scale: 100.0
  w_r_adapt: false
