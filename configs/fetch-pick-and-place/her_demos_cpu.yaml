# HER with demonstrations at CPU scale. Changes from her_demos.yaml, all for wall time on 2 cores:
#   offpolicy.total_steps 5M -> 400k per seed (2 seeds in about 45 minutes of the issue's 2-hour budget),
#   offpolicy.batch_size 1024 -> 256 and her.demo_batch_size 128 -> 32 (the same 1 : 8 mix; HER's own batch
#   per worker is 256), offpolicy.buffer_size 1M -> 200k (the last half of the run), seeds 1 -> 2.
base: her_demos.yaml
offpolicy:
  total_steps: 400_000
  batch_size: 256
  buffer_size: 200_000
her:
  demo_batch_size: 32
run:
  seeds: 2
