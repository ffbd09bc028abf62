# Reward phasing V1 ("constant phasing") on PyFlags at CPU scale (a preset to try on 2 cores; the paper's
# result for reward phasing is on Fetch). Starts from reward.yaml; every change is for wall time only (as in
# temporal_cpu.yaml):
#   env.horizon 20480 -> 1024, network.hidden (512, 512) -> (128, 128)
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096), num_minibatches 8 -> 4
#   ppo.total_steps -> 6,000,000 per seed, reward.update_every 200 -> 60 (beta 1 after 1,200 of 1,464 updates)
#   run.seeds 1 -> 4
# Unchanged: gamma, lambda, lr, clipping, ent_coef, alpha 0.05, the discriminator, 50 demonstrations.
base: reward.yaml
env:
  horizon: 1024
network:
  hidden: [128, 128]
ppo:
  total_steps: 6_000_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
reward:
  update_every: 60
run:
  seeds: 4
  chunk_iterations: 20
  checkpoint_every: 2
