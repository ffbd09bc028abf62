# HER with demonstrations (DDPG + demonstration buffer + Q-filtered BC) on PyFlags, Table A.4: (512, 512)
# networks, Q and pi learning rates 1e-4, 50 demonstration episodes of 20,480 steps; the rest Nair et al.'s
# (batch 1024 with 128 demonstration samples, actor loss 0.001 x RL + 0.0078 x BC, Polyak 0.95).
# PyFlags has no goal, so HER has nothing to relabel: her.relabel none (docs/baselines.md). The actor's
# tanh output drives the env's "unit" action space (fire where a >= 0); the demonstrator's actions are
# mapped into it. No early termination: every stored step is valid.
method: her_demos
env:
  name: pyflags
  horizon: 20480
  action_space: unit
  opponent_noise: 0.2     # the protocol of the phasing presets (see temporal.yaml)
offpolicy:
  total_steps: 30_000_000
  num_envs: 1
  updates: 400
  batch_size: 1024
  buffer_size: 1_000_000
  gamma: 0.99
  polyak: 0.95
  actor_learning_rate: 0.0001
  critic_learning_rate: 0.0001
  hidden: [512, 512]
  activation: tanh
  action_l2: 1.0
  noise_eps: 0.1
  random_eps: 0.1
  clip_return: true
her:
  relabel: none
  demo_episodes: 50
  demo_batch_size: 128
  rl_coef: 0.001
  bc_coef: 0.0078
  q_filter: true
run:
  seed: 0
  seeds: 1
  chunk_iterations: 2
  checkpoint_every: 1
