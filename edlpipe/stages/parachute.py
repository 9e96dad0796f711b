"""Built-in parachute stages and models (being written)."""
