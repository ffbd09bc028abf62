# RND on PPO on FetchSlide's sparse target reward at CPU scale: the settings of ppo_cpu.yaml, so the two
# compare on the same budget. Changes from rnd.yaml, all for wall time only: ppo.total_steps 64M -> 614,400
# per seed, run.seeds 1 -> 2, run.chunk_iterations 50 -> 25, run.checkpoint_every 1 -> 4.
base: rnd.yaml
ppo:
  total_steps: 614_400
run:
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
