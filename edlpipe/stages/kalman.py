"""Built-in kalman stages and models (being written)."""
