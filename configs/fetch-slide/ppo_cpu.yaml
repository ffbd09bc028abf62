# Plain PPO on FetchSlide's sparse target reward at CPU scale: the PPO settings of reward_cpu.yaml
# (Table A.2; total_steps 614,400 per seed, 2 seeds) without the dense reward.
base: ppo.yaml
ppo:
  total_steps: 614_400
run:
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
