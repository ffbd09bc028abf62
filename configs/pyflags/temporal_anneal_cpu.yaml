# Our default TP whose imitation term steps aside: once beta is 1, the coefficient 2 falls linearly to 0 over
# 250 iterations (1,024,000 env steps), then PPO alone improves on the rule's play. Row "TP V1 anneal" of
# `jaxphase reproduce pyflags-temporal` (docs/results.md, "Beyond the clean rule"; its comparison row is
# "PPO + BC anneal", ppo_bc_anneal_cpu.yaml, the same term with beta 1 from the start).
# temporal_cpu.yaml with temporal.imitation_decay none -> after_beta_1 (250 iterations, floor 0).
base: temporal_cpu.yaml
temporal:
  imitation_decay: after_beta_1   # the coefficient falls linearly to 0 over 250 iterations (1M steps) at beta 1
