"""Built-in atmosphere stages and models (being written)."""
