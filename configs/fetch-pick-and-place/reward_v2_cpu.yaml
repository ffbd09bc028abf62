# Reward phasing V2 ("random phasing": the dense reward at full weight with probability w = 1 - beta) on FetchPickAndPlace at CPU scale: about 12 minutes for 2 seeds on 2 cores
# (MuJoCo C backend, ~2,000 env steps/s in all). Starts from reward_v2.yaml (the paper's setting); every change is
# for wall time only:
#   ppo.total_steps 64M -> 614,400 per seed (600 PPO updates of 1024)
#   reward.update_every 200 -> 20 PPO updates, reward.alpha 0.015 -> 0.05 (beta 0.75 after 300 updates)
#   reward.late_alpha 0.001 -> 0.025 (beta 1 after 500 updates; the last 100 updates are the sparse task alone)
#   run.seeds 1 -> 2
# Unchanged: the network, gamma, lambda, lr, clipping, ent_coef, batch 1024, the discriminator, 50 demonstrations,
# the late-phase lr 0.00007 and ent_coef 0.001 from beta 0.75.
base: reward_cpu.yaml
reward:
  variant: random
