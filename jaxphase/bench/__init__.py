"""`jaxphase bench ...`: measurements, ours against the alternative side by side in one run: env steps/s
(env), PPO (ppo), off-policy (offpolicy, sb3-her), sweeps (sweep), startup and devices (scale_out), the MJX step
program (mjx_trace), reward phasing's demonstrations in memory (demo_memory), the demonstrator's score
(demonstrator). Research pilots are scripts in benchmarks/pilots/ (its README is the index)."""
