"""`jaxphase bench ...`: ours against the alternative, side by side in one run (env, fetch, ppo)."""
