"""Built-in gravity models (placeholder until the gravity issue lands)."""
