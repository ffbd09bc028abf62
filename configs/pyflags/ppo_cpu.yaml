# Plain PPO on PyFlags at CPU scale: a short run that shows the whole pipeline on 2 cores in minutes.
# Changes from ppo.yaml (Table A.5), all for wall time only:
#   env.horizon 20480 -> 2048, network.hidden (512, 512) -> (128, 128), ppo.total_steps -> 300k,
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096 instead of 20480), num_minibatches 8 -> 4,
#   run.seeds 1 -> 2, run.checkpoint_every 4 -> 2 (chunks).
# Also changed: env.opponent_noise 0.2 -> the env's default (red = the noise-free rule player); the phasing
# comparisons use ppo_temporal_cpu.yaml, which keeps ppo.yaml's 0.2.
method: ppo
env:
  name: pyflags
  horizon: 2048
network:
  hidden: [128, 128]
  activation: tanh
  shared: true
ppo:
  total_steps: 300_000
  num_envs: 16
  unroll_length: 256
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
  seeds: 2
  chunk_iterations: 5
  checkpoint_every: 2
