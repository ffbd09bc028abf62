# Temporal phasing V1 at CPU scale with the paper's assumption only: the demonstrator acts and its q is known,
# nothing else (no rule to query in the states the policy visits). Row "TP act-only" of
# `jaxphase reproduce pyflags-temporal` (docs/results.md, "What the curriculum adds").
# temporal_cpu.yaml (our default TP) with its imitation term restricted to what an act-only demonstrator gives:
#   temporal.bc_target rule_intent -> taken (the noisy action the demonstrator played, recorded as it acted)
#   temporal.imitation_steps all -> demo (only the demonstrator's own steps carry a label)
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
  beta_init: 0.0
  alpha: 0.1
  window: 50
  threshold: 0.0
  w_r_init: 0.001
  w_r_min: 0.000001
  w_r_max: 0.01
  log_z: maximise          # - w_r log Z in the loss (guided policy search); the spec writes + (docs/temporal_phasing.md)
  # + 2 x BC of the demonstrator's taken action on its own steps (docs/temporal_phasing.md)
  demo_loss: bc
  imitation_coef: 2.0
  bc_target: taken
  imitation_steps: demo
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
