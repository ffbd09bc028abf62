# PPO plus the imitation term of temporal_cpu.yaml, with no phasing: beta is 1 from the first step, so the
# policy acts on every step and 2 x BC toward the rule's action labels every step (DAgger inside PPO). The row
# that isolates the curriculum: "PPO + BC" of `jaxphase reproduce fetch-temporal` (docs/results.md, "Your own
# env: the examples, and temporal phasing on Fetch"), the same seeds and env steps as TP V1. Needs a rule you
# can query in any state. temporal_cpu.yaml with one change: temporal.beta_init 0 -> 1.
base: temporal_cpu.yaml
temporal:
  beta_init: 1.0           # no curriculum: the RL policy acts from the first step
