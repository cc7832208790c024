"""Particles: a structure of arrays on a Warp device, with capacity larger than the live count."""
import numpy as np
import warp as wp

from warpsph.kernels.common import dtype_of, vec_t
from warpsph.kernels.grid import permute_kernel

TAG_FLUID = 0
TAG_GHOST = 1
TAG_WALL = 2
TAG_BUFFER = 3  # moves with its constant velocity, state frozen (infinite-medium ends)

# name -> kind; "f" scalar float, "v" dim-vector, "i" int32, "l" int64
FIELDS = {
    "x": "v", "v": "v", "m": "f", "rho": "f", "h": "f", "e": "f", "p": "f", "cs": "f",
    "div_v": "f", "shock": "f", "ds": "f", "alpha": "f", "tag": "i", "id": "l",
}
# fields that carry state from one step to the next; the rest are recomputed every evaluation
STATE_FIELDS = ("x", "v", "m", "rho", "h", "e", "p", "cs", "div_v", "shock", "ds", "alpha", "tag", "id")


class Particles:
    """Particle fields in `wp.array`s of length `capacity`; the first `n` entries are live.

    The live count is kept both on the host (`n`, updated at adaptivity passes) and on the device
    (`n_dev`), so device-side split/merge and compaction never need a host round trip.
    """

    def __init__(self, dim, precision="float64", capacity=16, device=None):
        if dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
        self.dim = dim
        self.precision = precision
        self.dtype = dtype_of(precision)
        self.vec = vec_t(dim, self.dtype)
        self.device = wp.get_device(device)
        self.capacity = int(capacity)
        self.n = 0
        self.n_dev = wp.zeros(1, dtype=wp.int32, device=self.device)
        for name, kind in FIELDS.items():
            setattr(self, name, wp.zeros(self.capacity, dtype=self._wp_type(kind), device=self.device))

    def _wp_type(self, kind):
        return {"f": self.dtype, "v": self.vec, "i": wp.int32, "l": wp.int64}[kind]

    def _np_type(self, kind):
        return {"f": np.float32 if self.precision == "float32" else np.float64,
                "v": np.float32 if self.precision == "float32" else np.float64,
                "i": np.int32, "l": np.int64}[kind]

    @classmethod
    def from_numpy(cls, dim, precision="float64", device=None, capacity=None, **fields):
        x = np.asarray(fields["x"], dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        n = x.shape[0]
        cap = capacity if capacity is not None else max(16, int(n * 1.25) + 16)
        if cap < n:
            raise ValueError(f"capacity {cap} is smaller than the particle count {n}")
        p = cls(dim, precision, cap, device)
        fields = dict(fields)
        fields["x"] = x
        if "id" not in fields:
            fields["id"] = np.arange(n, dtype=np.int64)
        p.set_numpy(n, **fields)
        return p

    def set_numpy(self, n, **fields):
        """Set the live count to n and copy the given fields (numpy arrays of length n) in."""
        if n > self.capacity:
            self.grow(n)
        self.n = int(n)
        self.n_dev.assign(np.array([n], dtype=np.int32))
        for name, arr in fields.items():
            if name not in FIELDS:
                raise KeyError(f"unknown particle field {name!r}; fields are {sorted(FIELDS)}")
            kind = FIELDS[name]
            a = np.asarray(arr, dtype=self._np_type(kind))
            if kind == "v":
                a = a.reshape(n, -1)
                if a.shape[1] != self.dim:
                    raise ValueError(f"field {name!r} has {a.shape[1]} components, expected dim = {self.dim}")
            elif a.shape != (n,):
                a = np.broadcast_to(a, (n,)).copy()
            full = getattr(self, name).numpy()
            full[:n] = a
            getattr(self, name).assign(full)

    def to_numpy(self, fields=None):
        fields = FIELDS if fields is None else fields
        out = {}
        for name in fields:
            a = getattr(self, name).numpy()[: self.n]
            out[name] = np.array(a)
        return out

    def grow(self, capacity):
        """Reallocate every field to a larger capacity, keeping the live data."""
        capacity = int(capacity)
        if capacity <= self.capacity:
            return
        for name, kind in FIELDS.items():
            old = getattr(self, name)
            new = wp.zeros(capacity, dtype=self._wp_type(kind), device=self.device)
            wp.copy(new, old, count=self.capacity)
            setattr(self, name, new)
        self.capacity = capacity

    def permute(self, idx, extra=()):
        """Reorder the live particles: new[s] = old[idx[s]] for every state field (and `extra`
        objects' listed arrays, given as (object, attribute-name) pairs)."""
        targets = [(self, name) for name in STATE_FIELDS] + list(extra)
        for obj, name in targets:
            src = getattr(obj, name)
            dst = wp.empty_like(src)
            wp.launch(permute_kernel(src.dtype), dim=self.n, inputs=[src, idx, dst], device=self.device)
            setattr(obj, name, dst)

    def nbytes(self):
        """Device bytes held by the particle fields."""
        return sum(getattr(self, name).capacity for name in FIELDS)
