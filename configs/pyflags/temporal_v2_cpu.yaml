# Temporal phasing V2 ("random m steps", m = 4) at CPU scale.
# Everything else as temporal_cpu.yaml (V1 at CPU scale):
# Starts from temporal.yaml (Table A.1 and the spec); every change is for wall time only:
#   env.horizon 20480 -> 1024 (the shortest horizon where a third of the demonstrator's games are decided)
#   network.hidden (512, 512) -> (128, 128)
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096 instead of 20480), num_minibatches 8 -> 4
#   ppo.learning_rate 0.00003 -> 0.0003 (5x smaller batches and ~100x fewer steps than the paper)
#   ppo.total_steps -> 4,000,000 per seed (about 3,900 episodes; the paper trains 30,000 of 20,480 steps; 6M
#     before 2026-12-17: 4M lets the eight methods of the reproduction, 4 seeds each, fit 90 minutes)
#   run.seeds 1 -> 4
# Unchanged: gamma 0.99, lambda 0.94, clipping 0.3, ent_coef 0.005, alpha 0.1, window 50 episodes,
# threshold 0, beta_0 0, demonstrator noise 0.2, w_r 1e-3 in [1e-6, 1e-2], red = the same noisy rule player.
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
  mixing: block
  block_steps: 4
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
  # Departure from the appendix (docs/temporal_phasing.md, "Imitation that does not vanish"; pilots in
  # docs/results.md): + 2 x BC of the rule action on every step (DAgger), with fire labelled 1 through the
  # gun's reload (rule_intent: the same play; the `dagger` pilot of 2026-12-20 chose bc + rule_intent over
  # the SIL filter and the reload-gated label). temporal_appendix_cpu.yaml is the same preset without it.
  demo_loss: bc
  imitation_coef: 2.0
  bc_target: rule_intent
  imitation_steps: all
run:
  seed: 0
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
