"""Mars Pathfinder measurements plugin module (being written)."""
