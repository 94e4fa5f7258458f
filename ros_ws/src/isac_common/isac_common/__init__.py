"""isac_common: what every isac-uav package shares."""
