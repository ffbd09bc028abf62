"""jaxphase: task phasing (curricula from rule-based demonstrators) in JAX."""
__version__ = "0.1.0"
