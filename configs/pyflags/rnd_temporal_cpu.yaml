# RND on PPO on the protocol of the temporal-phasing CPU runs (a baseline row of `jaxphase reproduce
# pyflags-temporal --scale cpu`): ppo_temporal_cpu.yaml (same env: horizon 1024, red = the 0.2-noisy rule
# player; network, batch and 4M steps as temporal_cpu.yaml) with method rnd and rnd.yaml's rnd section
# (Table A.5 and Burda et al.; docs/baselines.md).
base: ppo_temporal_cpu.yaml
method: rnd
