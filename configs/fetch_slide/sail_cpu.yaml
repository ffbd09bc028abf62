# SAIL on TD3 at CPU scale. Changes from sail.yaml, all for wall time on 2 cores: total_steps 5M -> 200k per
# seed, 4 episodes (200 steps) and 40 updates per iteration (the same 1 update per 5 steps as HER's
# cycle, instead of 1,000 updates per 1,024 steps), buffer 1M -> 200k (the whole run), 2 seeds.
method: sail
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
offpolicy:
  total_steps: 200_000
  num_envs: 4
  updates: 40
  batch_size: 256
  buffer_size: 200_000
  gamma: 0.98
  polyak: 0.995
  actor_learning_rate: 0.0003
  critic_learning_rate: 0.0003
  hidden: [256, 256, 256]
  activation: relu
  action_l2: 0.0
  noise_eps: 0.1
  random_eps: 0.0
  clip_return: false
  policy_delay: 2
  target_noise: 0.2
  target_noise_clip: 0.5
sail:
  demo_episodes: 50
  demo_buffer_size: 50_000
  teacher_batch_size: 64
  disc_coef: 0.1
  disc_steps: 5
run:
  seed: 0
  seeds: 2
  chunk_iterations: 50
  checkpoint_every: 4
