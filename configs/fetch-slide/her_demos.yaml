# HER with demonstrations (Nair et al. 2018) on DDPG: the appendix takes Nair's hyperparameters for Fetch.
# Values of the HER-with-demos reference configuration: 3 x 256 ReLU networks, batch 1024 with 128
# demonstration samples, 100 demonstration episodes, actor loss 0.001 x RL + 0.0078 x Q-filtered BC,
# Polyak 0.95, Adam 1e-3, k = 4 future goals, 2 episodes and 40 updates per cycle, 1M transitions.
# reward_form paper (0/1 per step) as the other Fetch presets, so the curves share the axes.
method: her_demos
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
offpolicy:
  total_steps: 5_000_000
  num_envs: 2
  updates: 40
  batch_size: 1024
  buffer_size: 1_000_000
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
  demo_batch_size: 128
  rl_coef: 0.001
  bc_coef: 0.0078
  q_filter: true
run:
  seed: 0
  seeds: 1
  chunk_iterations: 50
  checkpoint_every: 4
