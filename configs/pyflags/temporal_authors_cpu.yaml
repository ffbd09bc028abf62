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
base: temporal_authors.yaml
env:
  horizon: 1024
network:
  hidden: [128, 128]
ppo:
  total_steps: 4_000_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
  learning_rate: 0.0003
run:
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
