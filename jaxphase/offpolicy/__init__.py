"""Off-policy learners with demonstrations: DDPG + HER + demos (Nair et al. 2018) and SAIL on TD3.

`replay` holds whole episodes (agent, demonstration and SAIL's teacher buffers), `her` relabels sampled
transitions with future goals, `networks` the deterministic actor and the critics, `losses` the TD and
actor objectives (Q-filtered behaviour cloning included), `sail` the teacher buffer's self-adaptive swap,
`train` the trainer (`make_train(config)`, the same shape as PPO's).
"""
