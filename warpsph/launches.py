"""Kernel launches: recorded commands on the CPU, plain `wp.launch` on CUDA.

Packing a kernel's arguments costs more than the launch itself: on the CPU backend, `wp.launch` of a kernel with 30
arrays takes about 100 us before the kernel runs, a recorded command (`wp.launch(..., record_cmd=True)`, replayed
with `Launch.launch()`) about 18 us. A step launches some twenty such kernels, so on a small problem (a 1D tube of a
thousand particles, most of the test suite) the packing was over half the step. `launch` keeps, per kernel, the
last few recorded commands with the inputs they were recorded with, and replays the one whose inputs are the same:
arrays by identity, every other argument by value; a new launch dimension is set on the command it reuses. A
recorded command holds its arrays, so the code that reallocates the particle, neighbour-list and work arrays calls
`forget`: the old arrays are freed, not kept alive by the commands recorded with them. CUDA launches plainly, in
blocks of CUDA_BLOCK threads (the driver does not capture its steps in a graph; replaying recorded commands there
too is an open lever, not yet measured: docs/decisions/recorded-launches.md).
"""
import weakref

import numpy as np
import warp as wp

CUDA_BLOCK = 128  # threads per CUDA block: the heavy pair passes hold 100-255 registers a thread, and blocks of 128
# pack a multiprocessor tighter than Warp's default 256 (2D float64 step +11 %, 3D float32 +17 % on an H200,
# docs/decisions/register-cap.md)
SLOTS = 4  # recorded commands kept per kernel (the Newton passes use two: every pass but the last, and the last)

_cache = {}


class _Slot:
    __slots__ = ("keys", "dim", "cmd")

    def __init__(self, keys, dim, cmd):
        self.keys, self.dim, self.cmd = keys, dim, cmd


def _keys(inputs):
    out = []
    for v in inputs:
        if isinstance(v, wp.array):
            out.append(weakref.ref(v))  # identity (the command itself holds the array, see forget)
        elif isinstance(v, np.ndarray):
            return None  # a NumPy argument is converted anew by every launch: not recorded
        else:
            out.append(v)
    return out


def _same(keys, inputs):
    if len(keys) != len(inputs):
        return False
    for k, v in zip(keys, inputs):
        if type(k) is weakref.ref:
            if k() is not v:
                return False
        elif type(k) is not type(v) or not (k == v):
            return False
    return True


def forget():
    """Drop every recorded command (and so the arrays it holds): called where the solver's arrays are reallocated."""
    _cache.clear()


def launch(kernel, dim, inputs, device=None, key=None):
    """`wp.launch(kernel, dim=dim, inputs=inputs, device=device)`, replaying a recorded command on the CPU.
    `key` gives a kernel launched on more than SLOTS sets of arrays in turn (one gather over every particle field) a
    set of slots per key."""
    dev = device if isinstance(device, wp.Device) else wp.get_device(device)
    if not dev.is_cpu or dim == 0:
        wp.launch(kernel, dim=dim, inputs=inputs, device=dev, block_dim=CUDA_BLOCK)
        return
    slots = _cache.setdefault((kernel, dev.alias, key), [])
    for i, sl in enumerate(slots):
        if _same(sl.keys, inputs):
            if sl.dim != dim:
                sl.cmd.set_dim(dim)
                sl.dim = dim
            if i:
                slots.insert(0, slots.pop(i))
            sl.cmd.launch()
            return
    keys = _keys(inputs)
    if keys is None:
        wp.launch(kernel, dim=dim, inputs=inputs, device=dev)
        return
    cmd = wp.launch(kernel, dim=dim, inputs=inputs, device=dev, record_cmd=True)
    slots.insert(0, _Slot(keys, dim, cmd))
    del slots[SLOTS:]
    cmd.launch()
