"""`jaxphase reproduce ...`: the paper's figures at CPU or paper scale (pyflags_temporal, fetch_reward)."""
