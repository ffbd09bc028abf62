# PPO plus the advantage-filtered imitation term of temporal_filtered_cpu.yaml, with no phasing (beta 1 from
# the first step). Row "PPO + filtered BC", the comparison row of "TP V1 filtered BC".
# temporal_cpu.yaml with temporal.beta_init 0 -> 1 and temporal.demo_loss bc -> filtered_bc.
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
  demo_loss: filtered_bc   # no label on the RL steps whose own action had A > 0
  imitation_coef: 2.0
  bc_target: rule_intent
  imitation_steps: all
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
