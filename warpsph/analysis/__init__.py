"""Measures of snapshots against theory (numpy only): what the scenes' `measure()` functions return."""
from .bow_shock import bow_shock  # noqa: F401 (the public names)
from .double_mach import dmr_fronts  # noqa: F401
from .oblique_shock import ramp_shock, shock_thickness  # noqa: F401
from .reflected_shock import reflected_shock_state  # noqa: F401
from .surface_cp import biconvex_surface_cp  # noqa: F401
