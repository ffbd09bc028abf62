# SAIL on TD3 for PyFlags at CPU scale. Changes from sail.yaml, all for wall time on 2 cores:
#   env.horizon 20480 -> 1024 (the protocol of temporal_cpu.yaml, so the rows share its axes),
#   offpolicy.hidden (512, 512) -> (128, 128) (as the TP CPU presets),
#   offpolicy.total_steps -> 2M per seed (half the TP rows' 4M: this learner is bound by its updates, and the
#   whole reproduction must fit in 90 minutes), 4 episodes (4096 steps) and 64 updates per iteration,
#   offpolicy.batch_size 2048 -> 256 with 64 teacher samples, buffer 1M -> 300k (163 MB per seed),
#   sail.demo_buffer_size 600k -> 51,200 transitions (the 50 demonstration episodes of 1024 steps),
#   2 seeds, checkpoints every 100 iterations.
base: sail.yaml
env:
  horizon: 1024
offpolicy:
  total_steps: 2_000_000
  num_envs: 4
  updates: 64
  batch_size: 256
  buffer_size: 300_000
  hidden: [128, 128]
sail:
  demo_buffer_size: 51_200
  teacher_batch_size: 64
run:
  seeds: 2
  chunk_iterations: 20
  checkpoint_every: 5
  keep_checkpoints: 2
