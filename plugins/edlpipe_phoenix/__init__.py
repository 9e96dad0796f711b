"""Mars Phoenix (2008) mission plugin (frames and published inputs; telemetry simulator to come)."""
