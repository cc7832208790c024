"""Particles: a structure of arrays on a Warp device, with capacity larger than the live count."""
import numpy as np
import warp as wp

from warpsph.kernels.common import dtype_of, vec_t
from warpsph.kernels.grid import permute_kernel, put_back_kernel

from warpsph.kernels.layout import Tag
from warpsph.launches import forget, launch

# the tags by their old names (kernels/layout.py holds them)
TAG_FLUID, TAG_GHOST, TAG_WALL, TAG_BUFFER, TAG_INLET, TAG_DRIVEN = (int(t) for t in Tag)

# name -> kind; "f" scalar float, "v" dim-vector, "i" int32, "l" int64
FIELDS = {
    "x": "v", "v": "v", "m": "f", "rho": "f", "h": "f", "e": "f", "p": "f", "cs": "f",
    "div_v": "f", "shock": "f", "ds": "f", "alpha": "f", "tag": "i", "id": "l",
    # walls: for a ghost its outward wall normal, depth below the surface and fixed volume; for a
    # fluid particle next to a wall the normal and distance of the nearest surface point (shield)
    "wn": "v", "wd": "f", "vol": "f",
}
# fields that carry state from one step to the next; the rest are recomputed every evaluation
STATE_FIELDS = ("x", "v", "m", "rho", "h", "e", "p", "cs", "div_v", "shock", "ds", "alpha", "tag", "id",
                "wn", "wd", "vol")
WALL_FIELDS = ("wn", "wd", "vol")  # allocated only when the scene has walls


def host_copy(arr, n):
    """A host array holding arr[:n]: on a GPU only those n rows are copied (not the array's whole capacity); on the
    CPU a copy, not a view of the device array."""
    if n == 0:  # nothing crosses: an empty array of the field's shape and type
        dt = arr.dtype
        return np.empty((0,) + tuple(arr.shape[1:]) + tuple(getattr(dt, "_shape_", ())),
                        dtype=wp.dtype_to_numpy(getattr(dt, "_wp_scalar_type_", dt)))
    part = arr[:n].numpy()
    return part if arr.device.is_cuda else np.array(part)


def field_type(kind, dim, dtype):
    """The Warp type of a particle field of kind "f", "v", "i" or "l" (FIELDS) in `dim` dimensions at `dtype`."""
    return {"f": dtype, "v": vec_t(dim, dtype), "i": wp.int32, "l": wp.int64}[kind]


_ZEROS = {}


def _zero(dtype):
    """The zero of a field's type, one object per type (a recorded launch matches it by identity)."""
    z = _ZEROS.get(dtype)
    if z is None:
        z = _ZEROS[dtype] = dtype() if wp.types.type_is_vector(dtype) else dtype(0)
    return z


class Particles:
    """Particle fields in `wp.array`s of length `capacity`; the first `n` entries are live.

    The live count is kept both on the host (`n`, updated at adaptivity passes) and on the device
    (`n_dev`), so device-side split/merge and compaction never need a host round trip.
    """

    def __init__(self, dim, precision="float64", capacity=16, device=None, walls=False):
        if dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
        self.dim = dim
        self.precision = precision
        self._scratch = {}  # permute's scratch arrays, kept on the CPU (see permute)
        self.dtype = dtype_of(precision)
        self.vec = vec_t(dim, self.dtype)
        self.device = wp.get_device(device)
        self.capacity = int(capacity)
        self.n = 0
        self.n_dev = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.walls = bool(walls)
        # the fields held per particle; without walls the wall fields are 1-long placeholders
        self.fields = [f for f in FIELDS if self.walls or f not in WALL_FIELDS]
        self.state_fields = [f for f in STATE_FIELDS if f in self.fields]
        for name, kind in FIELDS.items():
            size = self.capacity if name in self.fields else 1
            setattr(self, name, wp.zeros(size, dtype=self._wp_type(kind), device=self.device))

    def _wp_type(self, kind):
        return field_type(kind, self.dim, self.dtype)

    def _np_type(self, kind):
        return {"f": np.float32 if self.precision == "float32" else np.float64,
                "v": np.float32 if self.precision == "float32" else np.float64,
                "i": np.int32, "l": np.int64}[kind]

    @classmethod
    def from_numpy(cls, dim, precision="float64", device=None, capacity=None, walls=None, **fields):
        x = np.asarray(fields["x"], dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        n = x.shape[0]
        cap = capacity if capacity is not None else max(16, int(n * 1.25) + 16)
        if cap < n:
            raise ValueError(f"capacity {cap} is smaller than the particle count {n}")
        if walls is None:
            walls = any(k in fields for k in WALL_FIELDS)
        p = cls(dim, precision, cap, device, walls=walls)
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
            if name not in self.fields:
                continue  # a wall field in a wall-less set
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

    def append_numpy(self, **fields):
        """Append particles (numpy arrays of one length k) after the live ones, on the device; fields
        not given are zero. Grows the arrays when needed. Returns k."""
        unknown = set(fields) - set(FIELDS)
        if unknown:
            raise KeyError(f"unknown particle field(s) {sorted(unknown)}; fields are {sorted(FIELDS)}")
        k = len(np.asarray(fields["x"]).reshape(-1, self.dim))
        if k == 0:
            return 0
        n = self.n
        if n + k > self.capacity:
            self.grow(int((n + k) * 1.25) + 64)
        for name in self.fields:
            kind = FIELDS[name]
            dst = getattr(self, name)
            if name in fields:
                a = np.asarray(fields[name], dtype=self._np_type(kind))
                a = a.reshape(k, self.dim) if kind == "v" else np.broadcast_to(a, (k,)).copy()
                wp.copy(dst, wp.array(a, dtype=self._wp_type(kind), device=self.device), dest_offset=n, count=k)
            else:
                wp.copy(dst, wp.zeros(k, dtype=self._wp_type(kind), device=self.device), dest_offset=n, count=k)
        self.n = n + k
        self.n_dev.assign(np.array([self.n], dtype=np.int32))
        return k

    def to_numpy(self, fields=None):
        """Host copies of the live particles' fields (only the first n slots cross from a GPU)."""
        fields = self.fields if fields is None else fields
        return {name: host_copy(getattr(self, name), self.n) for name in fields if name in self.fields}

    def grow(self, capacity):
        """Reallocate every field to a larger capacity, keeping the live data."""
        capacity = int(capacity)
        if capacity <= self.capacity:
            return
        forget()  # the commands recorded with the old arrays can match no launch again
        for name in self.fields:
            kind = FIELDS[name]
            old = getattr(self, name)
            new = wp.zeros(capacity, dtype=self._wp_type(kind), device=self.device)
            wp.copy(new, old, count=self.capacity)
            setattr(self, name, new)
        self.capacity = capacity

    def permute(self, idx, extra=(), spare=None):
        """Reorder the live particles: new[s] = old[idx[s]] for every state field (and `extra`
        objects' listed arrays, given as (object, attribute-name) pairs). The slots past the live
        ones are zeroed: particles created there later (inlet, splits) then never read leftover
        memory, whose contents differ from run to run. In place: each array is gathered into a spare one and put
        back (two launches), so every array keeps its identity and the launches recorded with it stay valid
        (warpsph/launches.py). `spare(obj, name)` may lend an array of the same type and length that holds nothing
        needed (the solver's device checkpoint once its chunk is accepted); else one scratch array per type,
        kept on the CPU and made for the call on CUDA, where device memory is counted."""
        targets = [(self, name) for name in self.state_fields] + list(extra)
        scratch = self._scratch if self.device.is_cpu else {}
        for key in [k for k in scratch if k[1][0] != self.capacity]:
            del scratch[key]  # of the size before the arrays grew
        for obj, name in targets:
            a = getattr(obj, name)
            tmp = spare(obj, name) if spare is not None else None
            kept = tmp is not None or self.device.is_cpu  # an array the recorded launches may name again
            if tmp is None:
                key = (a.dtype, a.shape)
                if key not in scratch:
                    scratch[key] = wp.empty_like(a)
                tmp = scratch[key]
            launch(permute_kernel(a.dtype), dim=self.n, inputs=[a, idx, tmp], device=self.device, key=name,
                   record=kept)
            launch(put_back_kernel(a.dtype), dim=a.shape[0], inputs=[tmp, self.n, _zero(a.dtype), a],
                   device=self.device, key=name, record=kept)

    def nbytes(self):
        """Device bytes held by the particle fields."""
        return sum(getattr(self, name).capacity for name in self.fields)
