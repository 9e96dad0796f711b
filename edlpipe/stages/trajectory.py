"""Built-in trajectory stages and models (being written)."""
