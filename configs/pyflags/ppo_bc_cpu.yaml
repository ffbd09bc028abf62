# PPO plus our default TP's imitation term, with no phasing: beta is 1 from the first step, so the policy acts
# on every step and 2 x BC toward the rule action labels every step (DAgger inside PPO). The comparison row
# of our default TP: "PPO + BC" in `jaxphase reproduce pyflags-temporal` (docs/results.md, "What the
# curriculum adds"). Needs a rule you can query in any state.
# temporal_cpu.yaml with one change: temporal.beta_init 0 -> 1.
base: temporal_cpu.yaml
temporal:
  beta_init: 1.0           # no curriculum: the RL policy acts from the first step
