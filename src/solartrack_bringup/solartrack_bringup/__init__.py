"""Launch and parameter files of the solartrack graph (no Python API)."""
