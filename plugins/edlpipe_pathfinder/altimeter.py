"""Mars Pathfinder altimeter plugin module (being written)."""
