"""Open boundaries of a scene: a supersonic inlet and outlets (kernels in kernels/open.py)."""
from dataclasses import dataclass

import numpy as np

from warpsph.errors import WarpsphError


@dataclass
class Inlet:
    """Supersonic inflow through the plane x = x (axis 0), coming from x < x.

    template: (k, dim) positions of one lattice layer (only the transverse components are used);
    spacing: the lattice spacing along x; buffer: length of the inlet buffer upstream of the plane
    (at least a kernel support plus the distance the flow travels between two open passes).
    """
    x: float
    spacing: float
    template: np.ndarray
    rho: float
    v: tuple
    e: float
    h: float
    buffer: float

    def validate(self, dim):
        t = np.asarray(self.template, dtype=np.float64)
        if t.ndim != 2 or t.shape[1] != dim or len(t) == 0:
            raise WarpsphError(f"inlet template must be a non-empty (k, {dim}) array, got shape {t.shape}")
        if not (self.rho > 0 and self.e > 0 and self.h > 0 and self.spacing > 0):
            raise WarpsphError(f"inlet state needs positive rho, e, h and spacing (rho={self.rho}, e={self.e}, "
                               f"h={self.h}, spacing={self.spacing})")
        if len(self.v) != dim or not self.v[0] > 0:
            raise WarpsphError(f"inlet velocity {self.v} must have {dim} components and flow towards +x")
        if not self.buffer > 0:
            raise WarpsphError(f"inlet buffer length {self.buffer} must be positive")


@dataclass
class OpenBoundaries:
    """inlet: an Inlet or None. outlet_lo / outlet_hi: per axis the outlet plane position on the
    low / high side, or None for no outlet there. remove_after: frozen particles this far past an
    outlet plane are removed."""
    inlet: Inlet = None
    outlet_lo: tuple = None
    outlet_hi: tuple = None
    remove_after: float = 0.0

    def validate(self, dim):
        if self.inlet is not None:
            self.inlet.validate(dim)
        for name in ("outlet_lo", "outlet_hi"):
            val = getattr(self, name)
            if val is not None and len(val) != dim:
                raise WarpsphError(f"{name} needs {dim} entries (None where there is no outlet)")
        if (self.outlet_lo or self.outlet_hi) and not self.remove_after > 0:
            raise WarpsphError(f"outlets need a positive removal distance, got remove_after = {self.remove_after}")

    def planes(self, dim):
        lo = [-1e30 if (self.outlet_lo is None or self.outlet_lo[k] is None) else float(self.outlet_lo[k])
              for k in range(dim)]
        hi = [1e30 if (self.outlet_hi is None or self.outlet_hi[k] is None) else float(self.outlet_hi[k])
              for k in range(dim)]
        return lo, hi


def open_lengths(dx, eta, skin, travel_max=0.25):
    """Lengths for an inlet/outlet set-up at lattice spacing dx: the neighbour search radius, the flow
    travel allowed between two open passes (40 spacings, at most travel_max), the inlet buffer
    (search radius + travel) and how far past an outlet frozen particles are kept."""
    from warpsph.kernels.common import SUPPORT
    reach = SUPPORT * eta * dx * skin
    travel = min(40.0 * dx, travel_max)
    return reach, travel, reach + travel, 2.0 * reach + 2.0 * dx
