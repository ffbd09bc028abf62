# The shared warm start and reward phasing V1 from it, on FetchPickAndPlace at the released run's scale
# (`jaxphase reproduce fetch-reward` pretrains once with `jaxphase pretrain` and starts RP V1, RP V2 and PPO from
# the same parameters with --init-from; `jaxphase train` on this file alone pretrains, then trains).
# = reward_authors.yaml (the authors' PPO, discriminator, w_init 0.15 and schedule) with:
#   ppo.normalize_observations true: the observation statistics start from the demonstrations' (pretrain)
#   pretrain: behaviour cloning (3,000 steps, log-std held and then set at -2) and value pretraining (3,000
#     steps) on the demonstrations, then 4 DAgger rounds of 128 episodes (the clone plays, the rule labels its
#     states, 1,500 more steps each). Pilot (docs/results.md, "The warm start"): BC alone plays at the zero-action
#     floor (per-step success 0.03-0.05, held-out action MSE 0.004-0.006); DAgger raises the clone to 0.35-0.39
#     (the rule player: 0.378).
base: reward.yaml
network:
  shared: false
  init_log_std: 0.0
ppo:
  total_steps: 6_100_000
  num_minibatches: 1
  learning_rate: 0.00007
  ent_coef: 0.001
  max_grad_norm: 10.0
reward:
  disc_learning_rate: 0.00007
  disc_epochs: 4
  demo_episodes: 1536
  w_init: 0.15
  late_alpha: 0.01
pretrain:
  bc_steps: 3000
  value_steps: 3000
  log_std: -2.0
  dagger_rounds: 4
  dagger_episodes: 128
  dagger_steps: 1500
