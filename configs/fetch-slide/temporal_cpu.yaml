# Temporal phasing V1 on FetchSlide from scratch at CPU scale: a row of the matrix the paper left empty
# (it phases Fetch by reward only; issue 39). ppo_cpu.yaml's PPO (Table A.3's network and hyperparameters,
# 614,400 env steps x 2 seeds), with our default TP's options (configs/pyflags/temporal_cpu.yaml): V1 mixing,
# the dynamic schedule, 2 x BC toward the rule's action on every step. The demonstrator is the per-step noisy
# rule player (one draw for the whole action: the rule's, jittered by N(0, 0.1^2), with probability 0.8, else
# four uniform values; log q its density), the player the authors' code mixes with. The episode score is the
# number of steps at the goal (reward_form paper: 0/1 per step, of 50); beta rises by alpha after a window of
# 64 episodes whose mean score reaches the threshold: the noisy demonstrator's own mean, 512 episodes of
# `jaxphase bench demonstrator configs/fetch-*/temporal_cpu.yaml` (docs/results.md).
base: ppo_cpu.yaml
method: temporal
temporal:
  mixing: step
  schedule: dynamic
  demo_noise: 0.2
  demo_noise_mode: per_step
  demo_jitter: 0.1
  window: 64
  threshold: 3.6           # the noisy demonstrator: 3.57 +- 0.33 steps at the goal per episode (clean rule 6.84 +- 0.48)
  alpha: 0.1
  demo_loss: bc
  imitation_coef: 2.0
  bc_target: rule
  imitation_steps: all
