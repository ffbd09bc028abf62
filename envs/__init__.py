"""Environments for jaxphase (no import of jaxphase here)."""
