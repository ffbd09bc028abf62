# RND (Burda et al. 2019) on PPO on FetchSlide's sparse target reward (0/1 per step), a baseline of the paper.
# PPO values from Table A.5 (RND: PPO hyperparameters, P&P & FS row): network (256, 256, 256) tanh, its hidden
# layers shared by the actor and the extrinsic and intrinsic value heads (appendix A.2), gamma 0.98, lambda
# 0.95, lr 0.0003, clipping 0.2, ent_coef 0.005, batch_size 1024 (num_envs x unroll_length = 32 x 32), the rest
# as ppo.yaml. Target and predictor networks: 2 hidden layers of 32 tanh nodes, 16 output features (appendix
# A.2, every domain). Not in the paper (Burda et al.'s values): rnd.ext_coef 2, int_coef 1, gamma_int 0.99,
# update_proportion 0.25, obs_clip 5; rnd.learning_rate (= the PPO lr) is our choice.
method: rnd
env:
  name: fetch-slide
  horizon: 50
  backend: auto
  reward_form: paper
network:
  hidden: [256, 256, 256] # Table A.5
  activation: tanh
  shared: true            # appendix A.2: hidden layers shared by the actor and both value functions
ppo:
  total_steps: 64_000_000
  num_envs: 32
  unroll_length: 32       # 32 x 32 = 1024 = Table A.5 batch_size
  num_minibatches: 4
  update_epochs: 4
  gamma: 0.98             # Table A.5 (the extrinsic discount)
  gae_lambda: 0.95        # Table A.5
  learning_rate: 0.0003   # Table A.5
  clip_eps: 0.2           # Table A.5
  ent_coef: 0.005         # Table A.5
  vf_coef: 0.5
  max_grad_norm: 0.5
rnd:
  hidden: [32, 32]        # appendix A.2
  activation: tanh        # appendix A.2
  features: 16            # appendix A.2
  learning_rate: 0.0003
  update_proportion: 0.25 # Burda et al.
  ext_coef: 2.0           # Burda et al.
  int_coef: 1.0           # Burda et al.
  gamma_int: 0.99         # Burda et al.
  obs_clip: 5.0           # Burda et al.
run:
  seed: 0
  seeds: 1
  chunk_iterations: 50
  checkpoint_every: 1
