# HER with demonstrations on PyFlags at CPU scale. Changes from her_demos.yaml, all for wall time on 2 cores:
#   env.horizon 20480 -> 1024 (the protocol of temporal_cpu.yaml, so the rows share its axes),
#   offpolicy.hidden (512, 512) -> (128, 128) (as the TP CPU presets),
#   offpolicy.total_steps -> 2M per seed (half the TP rows' 4M: this learner is bound by its updates, and the
#   whole reproduction must fit in 90 minutes), 4 episodes (4096 steps) and 64 updates per iteration,
#   offpolicy.batch_size 1024 -> 256 with her.demo_batch_size 128 -> 32 (the same 1 : 8 mix),
#   offpolicy.buffer_size 1M -> 300k (the last ~290 episodes; 163 MB per seed), 2 seeds, checkpoints every
#   100 iterations.
method: her_demos
env:
  name: pyflags
  horizon: 1024
  action_space: unit
  opponent_noise: 0.2
offpolicy:
  total_steps: 2_000_000
  num_envs: 4
  updates: 64
  batch_size: 256
  buffer_size: 300_000
  gamma: 0.99
  polyak: 0.95
  actor_learning_rate: 0.0001
  critic_learning_rate: 0.0001
  hidden: [128, 128]
  activation: tanh
  action_l2: 1.0
  noise_eps: 0.1
  random_eps: 0.1
  clip_return: true
her:
  relabel: none
  demo_episodes: 50
  demo_batch_size: 32
  rl_coef: 0.001
  bc_coef: 0.0078
  q_filter: true
run:
  seed: 0
  seeds: 2
  chunk_iterations: 20
  checkpoint_every: 5
  keep_checkpoints: 2
