# SAIL (Zhu et al. 2022) on TD3, Table A.6 for P&P and FS: (256, 256, 256) networks, gamma 0.98, buffer 1M,
# demo buffer 50,000 transitions (1,000 episodes: room for the agent's better ones), 50 demonstrations,
# batch 256, one training round per 1,024 steps (~20 episodes of 50). TD3's own settings (Fujimoto et al.):
# policy delay 2, target noise 0.2 clipped at 0.5, tau 0.005 (polyak 0.995), Adam 3e-4 (assumed: the table
# gives no learning rate). The discriminator's reward weight and sizes are ours (docs/baselines.md).
method: sail
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
offpolicy:
  total_steps: 5_000_000
  num_envs: 20
  updates: 1000
  batch_size: 256
  buffer_size: 1_000_000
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
  seeds: 1
  chunk_iterations: 10
  checkpoint_every: 4
