"""Mars Pathfinder (1997) mission plugin: readers, aerodynamics, entry states, measurement models."""
