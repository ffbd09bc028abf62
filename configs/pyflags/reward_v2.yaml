# Reward phasing V2 ("random phasing": the dense reward at full weight with probability w = 1 - beta) on PyFlags, the paper's setting.
# Table A.2 (reward phasing PPO, PyFlags row): network (512, 512) tanh shared by actor and critic, gamma 0.99,
# lambda 0.95, lr 0.0003, clipping 0.2, ent_coef 0.005, batch_size 20480 (num_envs x unroll_length = 32 x 640),
# alpha 0.05, 50 demonstrations. Table A.3 (discriminator): (128, 128) ReLU, lr 0.0003.
# Spec: AIRL state-only, beta += alpha every 200 PPO updates; the appendix's late-phase changes are for P&P and
# FS only (late_phase false). The target reward is the game's (captures), as in plain PPO on PyFlags.
# Not in the paper (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, disc_epochs,
# disc_minibatches, total_steps (beta reaches 1 after 20 x 200 = 4,000 updates = 82M steps), the
# demonstrator = the rule player itself (demo_noise 0), env.opponent_noise 0.2 (as the temporal presets).
base: reward.yaml
reward:
  variant: random
