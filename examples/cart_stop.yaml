# Temporal phasing on an env written from scratch (examples/cart_stop.py): the PD controller shares control,
# beta grows as the team keeps stopping on the target. From the repository root:
#   jaxphase train examples/cart_stop.yaml --out runs/cart-stop
# Our default TP (configs/pyflags/temporal_cpu.yaml's options: V1 mixing, the dynamic schedule, 2 x BC toward
# the controller's action on every step), sized for a 64-step episode.
method: temporal
env:
  entry_point: examples/cart_stop.py:make_env   # a file, relative to the current directory
  kp: 1.0                                       # the controller's gains: keyword arguments of make_env
  kd: 0.5
network:
  hidden: [64, 64]
ppo:
  total_steps: 409_600
  num_envs: 32
  unroll_length: 64
  num_minibatches: 4
  update_epochs: 4
  learning_rate: 0.0003
  gamma: 0.98
  ent_coef: 0.0
temporal:
  demo_noise: 0.3
  demo_jitter: 0.1
  window: 32
  threshold: 4.0          # steps at rest per episode, of 64: the noisy controller scores 4.9 +- 0.4, the clean
                          # one 12.2 +- 0.9 (python benchmarks/demonstrator_scores.py examples/cart_stop.yaml)
  alpha: 0.1
  demo_loss: bc
  imitation_coef: 2.0
  bc_target: rule
  imitation_steps: all
run:
  seeds: 2
  chunk_iterations: 20
  eval_episodes: 16
