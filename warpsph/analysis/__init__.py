"""Measures of snapshots against theory (numpy only): what the scenes' `measure()` functions return."""
from .bow_shock import bow_shock  # noqa: F401 (the public name)
