"""Discovery: from a bathymetry to stable cycles, their certificates and a mission (DESIGN 10)."""
