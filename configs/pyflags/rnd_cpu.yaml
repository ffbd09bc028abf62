# RND on PPO on PyFlags at CPU scale: a short run that shows the whole pipeline on 2 cores in minutes.
# Changes from rnd.yaml (Table A.5), all for wall time only, the same as ppo_cpu.yaml's from ppo.yaml:
#   env.horizon 20480 -> 2048, env.opponent_noise 0.2 -> 0 (the default, as ppo_cpu.yaml),
#   network.hidden (512, 512) -> (128, 128), ppo.total_steps 100M -> 300k,
#   ppo.num_envs x unroll_length 32 x 640 -> 16 x 256 (batch 4096 instead of 20480), ppo.num_minibatches 8 -> 4,
#   run.seeds 1 -> 2, run.checkpoint_every 4 -> 2. The rnd section is rnd.yaml's.
base: rnd.yaml
env:
  horizon: 2048
  opponent_noise: 0.0  # the default (the base sets another)
network:
  hidden: [128, 128]
ppo:
  total_steps: 300_000
  num_envs: 16
  unroll_length: 256
  num_minibatches: 4
run:
  seeds: 2
  checkpoint_every: 2
