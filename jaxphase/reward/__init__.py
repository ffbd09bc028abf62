"""Reward phasing: demonstrations, the AIRL/GAIL discriminator, the dense-to-sparse schedule."""
