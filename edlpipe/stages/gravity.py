"""Built-in gravity stages and models (being written)."""
