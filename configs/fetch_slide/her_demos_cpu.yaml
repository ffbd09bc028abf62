# HER with demonstrations at CPU scale. Changes from her_demos.yaml, all for wall time on 2 cores:
#   offpolicy.total_steps 5M -> 400k per seed (2 seeds in about 45 minutes of the issue's 2-hour budget),
#   offpolicy.batch_size 1024 -> 256 and her.demo_batch_size 128 -> 32 (the same 1 : 8 mix; HER's own batch
#   per worker is 256), offpolicy.buffer_size 1M -> 200k (the last half of the run), seeds 1 -> 2.
method: her_demos
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
offpolicy:
  total_steps: 400_000
  num_envs: 2
  updates: 40
  batch_size: 256
  buffer_size: 200_000
  gamma: 0.98
  polyak: 0.95
  actor_learning_rate: 0.001
  critic_learning_rate: 0.001
  hidden: [256, 256, 256]
  activation: relu
  action_l2: 1.0
  noise_eps: 0.1
  random_eps: 0.1
  clip_return: true
her:
  relabel: future
  k: 4
  demo_episodes: 100
  demo_batch_size: 32
  rl_coef: 0.001
  bc_coef: 0.0078
  q_filter: true
run:
  seed: 0
  seeds: 2
  chunk_iterations: 50
  checkpoint_every: 4
