# Reward phasing V1 on FetchSlide with the settings of the authors' released code
# (../shared/spec/authors-code.md, "Reward phasing, Fetch"), at CPU scale. Every difference from reward_cpu.yaml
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
#   CPU scale (wall time only): every 40 PPO updates (theirs: 200), 614,400 steps per seed, 2 seeds.
# The authors train the discriminator on a rollout before its reward is computed: `reward.disc_update:
# before_reward`; this preset keeps ours (after the PPO update, on the same rollout), the order its measured
# rows ran with (docs/results.md). Not keyed (differs and stays): the authors squash actions with tanh (ours: a
# Gaussian the env clips).
base: reward_authors.yaml
ppo:
  total_steps: 614_400
reward:
  update_every: 40
run:
  seeds: 2
  chunk_iterations: 25
  checkpoint_every: 4
