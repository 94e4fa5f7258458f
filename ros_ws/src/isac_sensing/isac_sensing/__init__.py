"""ISAC physical layer: the paper's Section II system model and the echo-to-range sensing front end."""
