"""Built-in ingest stages (placeholder)."""
