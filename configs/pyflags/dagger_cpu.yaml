# DAgger alone, no RL: the policy acts on every step (beta 1) and learns only from 2 x BC toward the rule
# action on the states it visits (temporal.pg_coef 0 drops the PPO and IS terms; the critic still trains, and
# nothing reads it). Row "DAgger" of `jaxphase reproduce pyflags-temporal`: what imitation of a queryable
# rule gives with the same env steps and updates.
# temporal_cpu.yaml with: temporal.beta_init 0 -> 1, temporal.pg_coef 1 -> 0.
method: temporal
env:
  name: pyflags
  horizon: 1024
  opponent_noise: 0.2
network:
  hidden: [128, 128]
  activation: tanh
  shared: true
ppo:
  total_steps: 4_000_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.99
  gae_lambda: 0.94
  learning_rate: 0.0003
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
  beta_init: 1.0
  alpha: 0.1
  window: 50
  threshold: 0.0
  w_r_init: 0.001
  w_r_min: 0.000001
  w_r_max: 0.01
  log_z: maximise          # - w_r log Z in the loss (guided policy search); the spec writes + (docs/temporal_phasing.md)
  # Departure from the appendix (docs/temporal_phasing.md, "Imitation that does not vanish"; pilots in
  # docs/results.md): + 2 x BC of the rule action on every step (DAgger), with fire labelled 1 through the
  # gun's reload (rule_intent: the same play; the `dagger` pilot of 2026-12-20 chose bc + rule_intent over
  # the SIL filter and the reload-gated label). temporal_appendix_cpu.yaml is the same preset without it.
  demo_loss: bc
  imitation_coef: 2.0
  bc_target: rule_intent
  imitation_steps: all
  pg_coef: 0.0             # no policy gradient: DAgger alone
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
