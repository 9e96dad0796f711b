"""Built-in despike stages and models (being written)."""
