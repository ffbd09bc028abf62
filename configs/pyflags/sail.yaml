# SAIL (Zhu et al. 2022) on TD3 for PyFlags, Table A.6: (512, 512) networks, gamma 0.99, buffer 1M, demo
# buffer 600,000 transitions, 50 demonstrations, batch 2048, one training round every 20,480 steps (one
# episode). TD3's own settings (Fujimoto et al.): policy delay 2, target noise 0.2 clipped at 0.5, tau 0.005
# (polyak 0.995), Adam 3e-4 (assumed: the table gives no learning rate). The discriminator's reward weight
# and sizes are ours (docs/baselines.md). The actor drives the env's "unit" action space.
method: sail
env:
  name: pyflags
  horizon: 20480
  action_space: unit
  opponent_noise: 0.2     # the protocol of the phasing presets (see temporal.yaml)
offpolicy:
  total_steps: 30_000_000
  num_envs: 1
  updates: 1000
  batch_size: 2048
  buffer_size: 1_000_000
  gamma: 0.99
  polyak: 0.995
  actor_learning_rate: 0.0003
  critic_learning_rate: 0.0003
  hidden: [512, 512]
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
  demo_buffer_size: 600_000
  teacher_batch_size: 512
  disc_coef: 0.1
  disc_steps: 5
run:
  seed: 0
  seeds: 1
  chunk_iterations: 2
  checkpoint_every: 1
