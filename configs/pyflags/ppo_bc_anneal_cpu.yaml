# PPO plus the annealed imitation term of temporal_anneal_cpu.yaml, with no phasing: beta 1 from the first
# step, so the coefficient 2 falls to 0 over the first 250 iterations. Row "PPO + BC anneal", the comparison
# row of "TP V1 anneal" in `jaxphase reproduce pyflags-temporal`.
# temporal_cpu.yaml with temporal.beta_init 0 -> 1 and temporal.imitation_decay after_beta_1 (250, floor 0).
base: ppo_bc_cpu.yaml
temporal:
  imitation_decay: after_beta_1   # the coefficient falls linearly to 0 over 250 iterations (1M steps) at beta 1
