# SAIL on TD3 at CPU scale. Changes from sail.yaml, all for wall time on 2 cores: total_steps 5M -> 200k per
# seed, 4 episodes (200 steps) and 40 updates per iteration (the same 1 update per 5 steps as HER's
# cycle, instead of 1,000 updates per 1,024 steps), buffer 1M -> 200k (the whole run), 2 seeds.
base: sail.yaml
offpolicy:
  total_steps: 200_000
  num_envs: 4
  updates: 40
  buffer_size: 200_000
run:
  seeds: 2
  chunk_iterations: 50
