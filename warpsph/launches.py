"""Kernel launches through recorded commands, on the CPU and on CUDA.

Packing a kernel's arguments costs more than the launch itself: on the CPU backend, `wp.launch` of a kernel with 30
arrays takes about 100 us before the kernel runs, a recorded command (`wp.launch(..., record_cmd=True)`, replayed
with `Launch.launch()`) about 18 us. A step launches some twenty such kernels, so on a small problem (a 1D tube of a
thousand particles, most of the test suite) the packing was over half the step; on CUDA the same packing is the
host's share of a step that runs 1e5 particles in a millisecond or two (docs/decisions/recorded-launches.md).
`launch` keeps, per kernel, the last few recorded commands with the inputs they were recorded with, and replays the
one whose inputs are the same: arrays by identity, every other argument by value; a new launch dimension is set on
the command it reuses. A command does not keep its arrays alive (the argument list Warp keeps beside the packed
one, for its own capture of CPU launches, is dropped), and an array the caller dropped is never matched again: its
key is a weak reference. A launch whose arrays are made anew for it (a scan, a scratch array, a slice) passes
`record=False` and launches plainly. CUDA launches run in blocks of CUDA_BLOCK threads. While the driver captures
a chunk's step (`capturing`, docs/decisions/step-capture.md) the CPU's launches are plain ones: Warp's CPU capture
records a launch from the unpacked arguments a recorded command no longer holds.
"""
import weakref

import numpy as np
import warp as wp

CUDA_BLOCK = 128  # threads per CUDA block: the heavy pair passes hold 100-255 registers a thread, and blocks of 128
# pack a multiprocessor tighter than Warp's default 256 (2D float64 step +11 %, 3D float32 +17 % on an H200,
# docs/decisions/register-cap.md)
SLOTS = 4  # recorded commands kept per kernel (the Newton passes use two: every pass but the last, and the last)

_cache = {}
_capturing = False  # a step is being captured (warpsph.driver.run_steps)


class _Slot:
    __slots__ = ("keys", "dim", "cmd")

    def __init__(self, keys, dim, cmd):
        self.keys, self.dim, self.cmd = keys, dim, cmd


def _keys(inputs):
    out = []
    for v in inputs:
        if isinstance(v, wp.array):
            out.append(weakref.ref(v))  # identity; dead once the caller drops the array
        elif isinstance(v, np.ndarray):
            return None  # a NumPy argument is converted anew by every launch: not recorded
        else:
            out.append(v)
    return out


def _same(keys, inputs):
    if len(keys) != len(inputs):
        return False
    for k, v in zip(keys, inputs):
        if k is v:
            continue  # the caller's own object again (a kept scalar or vector: Warp's vector == is slow)
        if type(k) is weakref.ref:
            held = k()
            if held is None or held is not v:  # a dropped array matches nothing, not even a None
                return False
        elif type(k) is not type(v) or not (k == v):
            return False
    return True


def forget():
    """Drop every recorded command: called where the solver's arrays are reallocated, whose commands no launch can
    match again."""
    _cache.clear()


def launch(kernel, dim, inputs, device=None, key=None, record=True):
    """`wp.launch(kernel, dim=dim, inputs=inputs, device=device)`, replaying a recorded command where one matches.
    `key` gives a kernel launched on more than SLOTS sets of arrays in turn (one gather over every particle field) a
    set of slots per key; `record=False` launches plainly (arrays made for this one launch)."""
    dev = device if isinstance(device, wp.Device) else wp.get_device(device)
    block = {"block_dim": CUDA_BLOCK} if dev.is_cuda else {}
    if not record or dim == 0 or (_capturing and dev.is_cpu):
        # (Warp's CPU capture records a launch from its unpacked arguments, which a recorded command drops)
        wp.launch(kernel, dim=dim, inputs=inputs, device=dev, **block)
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
        wp.launch(kernel, dim=dim, inputs=inputs, device=dev, **block)
        return
    cmd = wp.launch(kernel, dim=dim, inputs=inputs, device=dev, record_cmd=True, **block)
    cmd.fwd_args = cmd.adj_args = None  # the packed arguments are all a replay reads: the arrays may be freed
    slots.insert(0, _Slot(keys, dim, cmd))
    del slots[SLOTS:]
    cmd.launch()


class capturing:
    """Within: launches go to Warp's capture as it needs them (plain on the CPU, recorded commands on CUDA)."""

    def __enter__(self):
        global _capturing
        self._was, _capturing = _capturing, True
        return self

    def __exit__(self, *exc):
        global _capturing
        _capturing = self._was
        return False
