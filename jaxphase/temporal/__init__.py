"""Temporal phasing: the demonstrator and the RL policy share control; the RL share beta grows to 1."""
