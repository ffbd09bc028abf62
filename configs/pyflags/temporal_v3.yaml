# Temporal phasing V3 ("fixed steps"): the RL policy controls a prefix of beta x horizon steps of each episode.
# Everything else as temporal.yaml (V1):
# Values from Table A.1 (temporal phasing PPO hyperparameters, PyFlags row): network (512, 512) tanh shared by actor and critic, gamma 0.99,
# lambda 0.94, lr 0.00003, clipping 0.3, ent_coef 0.005, batch_size 20480 (num_envs x unroll_length =
# 32 x 640), alpha 0.1. Appendix A.2: beta += alpha when the last 50 episodes scored >= 0, else re-train.
# Spec (shared/spec/phasing.md): beta_0 = 0, demonstrator noise eps 0.2, w_r from 1e-3 within [1e-6, 1e-2].
# Not in the paper (our choices): num_minibatches, update_epochs, vf_coef, max_grad_norm, total_steps, and
# env.opponent_noise 0.2: red is the same eps-noisy rule player as the demonstrator, so that the
# demonstrator's expected score is 0 by symmetry and "score >= 0" means "at least as good" (appendix A.2).
base: temporal.yaml
temporal:
  mixing: prefix
