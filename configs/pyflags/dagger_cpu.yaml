# DAgger alone, no RL: the policy acts on every step (beta 1) and learns only from 2 x BC toward the rule
# action on the states it visits (temporal.pg_coef 0 drops the PPO and IS terms; the critic still trains, and
# nothing reads it). Row "DAgger" of `jaxphase reproduce pyflags-temporal`: what imitation of a queryable
# rule gives with the same env steps and updates.
# temporal_cpu.yaml with: temporal.beta_init 0 -> 1, temporal.pg_coef 1 -> 0.
base: ppo_bc_cpu.yaml
temporal:
  pg_coef: 0.0             # no policy gradient: DAgger alone
