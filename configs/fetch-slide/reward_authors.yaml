# Reward phasing V1 on FetchSlide with the settings of the authors' released code
# (../shared/spec/authors-code.md, "Reward phasing, Fetch"), at the released run's scale. Every difference from reward.yaml
# is its own key:
#   network.shared false, network.init_log_std 0.0     separate actor and critic (256, 256, 256) tanh, log-std 0
#   ppo.num_minibatches 1 (4 full-batch epochs), ppo.ent_coef 0.001, ppo.learning_rate 0.00007,
#   ppo.max_grad_norm 10, ppo.normalize_observations false (raw observations)
#   reward.disc_learning_rate 0.00007, reward.disc_epochs 4 (4 Adam steps of 1,024 + 1,024 per PPO update)
#   reward.demo_episodes 1024 (51,200 transitions, FetchSlide's)
#   reward.w_init 0.25 (FetchSlide's): the released run's start (the last stage of a chain; `jaxphase reproduce fetch-reward`
#     runs the chain w = 1, then 0.55, then 0.25 as three stages joined by --init-from)
#   the w schedule: -0.015 while w > 0.25 (alpha, late_beta 0.75), else -0.01 (late_alpha), with no change of
#     lr or entropy (late_learning_rate = learning_rate, late_ent_coef = ent_coef)
#   every 200 PPO updates, 6.1M steps (the released stage), 1 seed.
# The authors train the discriminator on a rollout before its reward is computed: `reward.disc_update:
# before_reward`; this preset keeps ours (after the PPO update, on the same rollout), the order its measured
# rows ran with (docs/results.md). Not keyed (differs and stays): the authors squash actions with tanh (ours: a
# Gaussian the env clips).
base: reward_warm.yaml
ppo:
  normalize_observations: false
pretrain:
  bc_steps: 0  # the default (the base sets another)
  dagger_episodes: 256  # the default (the base sets another)
  dagger_rounds: 0  # the default (the base sets another)
  dagger_steps: 1000  # the default (the base sets another)
  log_std: -1.0  # the default (the base sets another)
  value_steps: 0  # the default (the base sets another)
