"""Built-in ingest stages and models (being written)."""
