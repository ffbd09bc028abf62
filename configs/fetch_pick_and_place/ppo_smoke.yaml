# Fetch pick-and-place with plain PPO on the sparse reward: a smoke-scale preset (the values are ours, not the
# paper's) so that a run finishes in about a minute on 2 CPU cores with the MuJoCo C backend. The
# reward-phasing presets of the paper (Table A.2/A.3) come with issue 6.
method: ppo
env:
  name: fetch-pick-and-place
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [64, 64]
  activation: tanh
  shared: false
  init_log_std: -0.5
ppo:
  total_steps: 51_200
  num_envs: 64
  unroll_length: 50
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
run:
  seed: 0
  seeds: 2
  chunk_iterations: 4
  checkpoint_every: 4
