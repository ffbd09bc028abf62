"""RND (Burda et al. 2019) on PPO: a novelty bonus from the error of a predictor of a fixed random network."""
