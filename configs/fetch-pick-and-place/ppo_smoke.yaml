# Fetch pick-and-place with plain PPO on the sparse reward: a smoke-scale preset (the values are ours, not the
# paper's) so that a run finishes in about a minute on 2 CPU cores with the MuJoCo C backend. The
# reward-phasing presets of the paper (Table A.2/A.3) come with issue 6.
base: ppo_cpu.yaml
network:
  hidden: [64, 64]
  shared: false
ppo:
  total_steps: 51_200
  num_envs: 64
  unroll_length: 50
  ent_coef: 0.0
run:
  chunk_iterations: 4
