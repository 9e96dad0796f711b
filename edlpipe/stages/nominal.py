"""Built-in nominal stages and models (being written)."""
