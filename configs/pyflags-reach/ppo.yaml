# pyflags-reach: PyFlags without the opponent and with a dense progress reward (envs/pyflags/reach.py).
# A sanity task for the PPO trainer, not a task of the paper: the values are ours, chosen so that PPO
# learns it on 2 CPU cores in about a minute (tests/test_ppo_learns.py trains exactly this preset).
method: ppo
env:
  name: pyflags-reach
  horizon: 600
network:
  hidden: [64, 64]
  activation: tanh
  shared: false
  init_log_std: -0.5
ppo:
  total_steps: 800_000
  num_envs: 64
  unroll_length: 128
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
run:
  seed: 0
  seeds: 1
  chunk_iterations: 10
  checkpoint_every: 5
