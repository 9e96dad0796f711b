"""Built-in report stages and models (being written)."""
