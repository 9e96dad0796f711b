"""Mars Pathfinder entry_states plugin module (being written)."""
