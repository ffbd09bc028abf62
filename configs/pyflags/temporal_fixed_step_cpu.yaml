# Ablation "fixed step" at CPU scale: beta += 0.1 every 200 episodes regardless of the score.
# The paper steps every 1,000 of 30,000 episodes (beta = 1 after a third of training); 200 of our ~5,900 keeps that proportion.
# Everything else as temporal_cpu.yaml (V1 at CPU scale):
# Starts from temporal.yaml (Table A.1 and the spec); every change is for wall time only:
#   env.horizon 20480 -> 1024 (the shortest horizon where a third of the demonstrator's games are decided)
#   network.hidden (512, 512) -> (128, 128)
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096 instead of 20480), num_minibatches 8 -> 4
#   ppo.learning_rate 0.00003 -> 0.0003 (5x smaller batches and ~100x fewer steps than the paper)
#   ppo.total_steps -> 4,000,000 per seed (about 3,900 episodes; the paper trains 30,000 of 20,480 steps; 6M
#     before 2026-12-17: 4M lets the eight methods of the reproduction, 4 seeds each, fit 90 minutes)
#   run.seeds 1 -> 4
# Unchanged: gamma 0.99, lambda 0.94, clipping 0.3, ent_coef 0.005, alpha 0.1, window 50 episodes,
# threshold 0, beta_0 0, demonstrator noise 0.2, w_r 1e-3 in [1e-6, 1e-2], red = the same noisy rule player.
base: temporal_appendix_cpu.yaml
temporal:
  schedule: fixed
  fixed_interval: 200
