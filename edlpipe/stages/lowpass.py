"""Built-in lowpass stages and models (being written)."""
