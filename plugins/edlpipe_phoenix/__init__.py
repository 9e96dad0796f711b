"""Mars Phoenix (2008) mission plugin: published inputs and the OD77 entry-state model.

Phoenix follows Pathfinder in edlpipe's design: the same common stages, with mission-specific models registered
here (Karlgaard & Tynis, NASA TM-2019-220282). Real Phoenix telemetry is not available; the IMU simulator, IMU
reader and Phoenix measurement models (radar altimeter with scale factor, landing-site fix) are to come.
"""
