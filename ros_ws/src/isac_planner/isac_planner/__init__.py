"""Per-slot secure UAV trajectory design by successive convex approximation (CasADi/IPOPT)."""
