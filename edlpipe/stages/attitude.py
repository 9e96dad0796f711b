"""Built-in attitude stages and models (being written)."""
