"""The ISAC sensing front end: picks Bob's echo of each slot and publishes his range."""
