"""Mars Pathfinder aero plugin module (being written)."""
