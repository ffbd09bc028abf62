# Plain PPO on FetchPickAndPlace's sparse target reward (0/1 per step), the baseline of Figures A.4/A.5:
# the PPO settings of reward.yaml (Table A.2) without the dense reward.
method: ppo
env:
  name: fetch-pick-and-place
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [256, 256, 256]
  activation: tanh
  shared: true
ppo:
  total_steps: 64_000_000
  num_envs: 32
  unroll_length: 32
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_eps: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
run:
  seed: 0
  seeds: 1
  chunk_iterations: 50
  checkpoint_every: 1
