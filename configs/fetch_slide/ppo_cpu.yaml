# Plain PPO on FetchSlide's sparse target reward at CPU scale: the PPO settings of reward_cpu.yaml
# (Table A.2; total_steps 614,400 per seed, 2 seeds) without the dense reward.
method: ppo
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [256, 256, 256]
  activation: tanh
  shared: true
ppo:
  total_steps: 614_400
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
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
