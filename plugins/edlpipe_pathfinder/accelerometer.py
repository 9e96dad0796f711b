"""Mars Pathfinder accelerometer plugin module (being written)."""
