# Temporal phasing V1 on Fetch with the paper's assumption only: the demonstrator acts and its q is known,
# nothing else (no rule to query in the states the policy visits). Row "TP act-only" of
# `jaxphase reproduce fetch-temporal`, as configs/pyflags/temporal_act_only_cpu.yaml is for PyFlags.
# temporal_cpu.yaml with its imitation term restricted to what an act-only demonstrator gives:
#   temporal.bc_target rule -> taken (the noisy action the demonstrator played, recorded as it acted)
#   temporal.imitation_steps all -> demo (only the demonstrator's own steps carry a label)
base: temporal_cpu.yaml
temporal:
  bc_target: taken
  imitation_steps: demo
