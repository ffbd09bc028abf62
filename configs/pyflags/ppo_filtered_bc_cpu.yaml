# PPO plus the advantage-filtered imitation term of temporal_filtered_cpu.yaml, with no phasing (beta 1 from
# the first step). Row "PPO + filtered BC", the comparison row of "TP V1 filtered BC".
# temporal_cpu.yaml with temporal.beta_init 0 -> 1 and temporal.demo_loss bc -> filtered_bc.
base: ppo_bc_cpu.yaml
temporal:
  # Departure from the appendix (docs/temporal_phasing.md, "Imitation that does not vanish"; pilots in
  # docs/results.md): + 2 x BC of the rule action on every step (DAgger), with fire labelled 1 through the
  # gun's reload (rule_intent: the same play; the `dagger` pilot of 2026-12-20 chose bc + rule_intent over
  # the SIL filter and the reload-gated label). temporal_appendix_cpu.yaml is the same preset without it.
  demo_loss: filtered_bc   # no label on the RL steps whose own action had A > 0
