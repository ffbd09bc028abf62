# Our default TP with an advantage-filtered imitation term: the rule label is dropped on the RL policy's steps
# whose own action had a positive advantage (an on-policy stand-in for Nair et al.'s Q-filter;
# jaxphase/temporal/imitation.py). Row "TP V1 filtered BC" of `jaxphase reproduce pyflags-temporal`
# (docs/results.md, "Beyond the clean rule"; comparison row "PPO + filtered BC", ppo_filtered_bc_cpu.yaml).
# temporal_cpu.yaml with temporal.demo_loss bc -> filtered_bc.
base: temporal_cpu.yaml
temporal:
  # Departure from the appendix (docs/temporal_phasing.md, "Imitation that does not vanish"; pilots in
  # docs/results.md): + 2 x BC of the rule action on every step (DAgger), with fire labelled 1 through the
  # gun's reload (rule_intent: the same play; the `dagger` pilot of 2026-12-20 chose bc + rule_intent over
  # the SIL filter and the reload-gated label). temporal_appendix_cpu.yaml is the same preset without it.
  demo_loss: filtered_bc   # no label on the RL steps whose own action had A > 0
