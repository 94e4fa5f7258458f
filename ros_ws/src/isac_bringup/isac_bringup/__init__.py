"""Launch file, whole-graph run, MCAP record and replay for the isac-uav graph."""
