# Temporal phasing V1 on PyFlags as the authors' released code runs it (../shared/spec/authors-code.md), at
# the CPU scale of temporal_cpu.yaml (same env, network, batch, steps, seeds). Every behaviour of that code
# that differs from the appendix is switched on, each by its own key:
#   temporal.beta_update double          beta <- 2 beta + alpha: 0 -> 0.1 -> 0.3 -> 0.7 -> 1
#   temporal.free_first_window true      the first window passes whatever its score
#   temporal.pass_bar running_mean       a window passes at score >= max(0, mean of all earlier windows)
#   temporal.demo_noise_mode per_step    one noise draw per step: with probability 0.2 the whole action is uniform
#   temporal.demo_jitter 0.1 -> 0        the rule action exact
#   temporal.demo_q constant             stored q = 0.8^3 for a rule action, (0.2 x 0.5)^3 for a random one
#   temporal.z_form authors              the mask inside Z's clip (every RL step adds 0.7), L_RL over the minibatch
#   temporal.log_z minimise              + w_r log Z, as their loss (and the spec) write it
#   temporal.w_r_adapt false             w_r stays at 1e-3 (their graph holds the initial value)
#   temporal.reward_scale 100            +-100 per capture
#   ppo.gae_lambda 0.94 -> 0.95, ent_coef 0.005 -> 0.01, update_epochs 4 -> 3, network.init_log_std -0.5 -> 0
# Not reproduced: their one env of 20,480-step rollouts (CPU scale keeps 16 envs x 256 steps), the value
# loss clipped at eps, and their [-1, 1] Gaussian for speed and fire (ours: a Gaussian on [0, 1] speed and a
# Bernoulli fire; the env clips either way).
method: temporal
env:
  name: pyflags
  horizon: 1024
  opponent_noise: 0.2
network:
  hidden: [128, 128]
  activation: tanh
  shared: true
  init_log_std: 0.0
ppo:
  total_steps: 4_000_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
  update_epochs: 3
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.3
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
temporal:
  mixing: step
  demo_noise: 0.2
  demo_jitter: 0.0
  importance_sampling: true
  schedule: dynamic
  beta_init: 0.0
  alpha: 0.1
  window: 50
  threshold: 0.0
  w_r_init: 0.001
  w_r_min: 0.000001
  w_r_max: 0.01
  log_z: minimise
  beta_update: double
  free_first_window: true
  pass_bar: running_mean
  demo_noise_mode: per_step
  demo_q: constant
  z_form: authors
  reward_scale: 100.0
  w_r_adapt: false
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
