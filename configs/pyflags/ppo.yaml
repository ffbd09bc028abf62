# Plain PPO on PyFlags, the baseline of the paper. Values from Table A.5 (PPO hyperparameters, PyFlags row):
# network (512, 512) tanh shared by actor and critic, gamma 0.99, lambda 0.95, lr 0.0003, clipping 0.2,
# ent_coef 0.005, batch_size 20480 (here num_envs x unroll_length = 32 x 640).
# Not in the table (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, total_steps, and
# env.opponent_noise 0.2, the protocol shared with the temporal-phasing presets (see temporal.yaml).
method: ppo
env:
  name: pyflags
  horizon: 20480          # the paper's episode length
  opponent_noise: 0.2     # red = the same 0.2-noisy rule player as the demonstrator (protocol of the phasing presets)
network:
  hidden: [512, 512]      # Table A.5
  activation: tanh        # appendix A.2: tanh on every hidden node
  shared: true            # appendix A.2: hidden layers shared by actor and critic
ppo:
  total_steps: 100_000_000
  num_envs: 32
  unroll_length: 640      # 32 x 640 = 20480 = Table A.5 batch_size
  num_minibatches: 8
  update_epochs: 4
  gamma: 0.99             # Table A.5
  gae_lambda: 0.95        # Table A.5
  learning_rate: 0.0003   # Table A.5
  clip_eps: 0.2           # Table A.5
  ent_coef: 0.005         # Table A.5
  vf_coef: 0.5
  max_grad_norm: 0.5
run:
  seed: 0
  seeds: 1
  chunk_iterations: 5
  checkpoint_every: 4
