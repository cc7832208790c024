"""What a run will need, found before anything large is allocated: device memory, host memory, and the time a
step takes on this device class.

Device memory. The solver's arrays are all sized by its particle capacity, except a few that are not (wall
geometry, an inlet's layer, the neighbour table where the domain has fewer cells than particles). So the
solver is built, on the CPU, for two small evenly strided subsets of the scene's particles (every tag in
its share), its device arrays are counted (`device_bytes`), and the count is fitted by a + b * capacity and
taken to the full capacity. Nothing is run on the subsets and no kernel is compiled. The figure holds at the
start: an adaptive run or one with inflow grows its arrays when it creates particles.

Host memory: the snapshot copy of the state each output makes, and for the default integrator "auto" the host
copies of earlier states it keeps to redo a failure from (up to 6).

Time: the step's cost at the start, from the particle-step rates recorded in benchmarks/results/throughput.md for this
device class (`RATES`; on CUDA a step also costs at least a launch latency), and the number of steps at the
starting time step (cfl h / 2 c, the largest signal speed at rest); the flow changes the time step, so this is
an order of magnitude, not a bound.
"""
import copy
import math
import os

import numpy as np

from warpsph.errors import WarpsphError
from warpsph.state import initial_fields

# particle-steps per second, default integrator, by (device kind, dim, precision): CPU 2D and 3D from
# benchmarks/results/throughput.md (one Warp thread, 10k particles, warp 1.20.1), 1D from the Sod rows of
# accuracy.md; CUDA from throughput.md (an H100, 4M particles, CUDA graph; 1D taken as 2D's)
RATES = {("cpu", 1, "float64"): 2.0e5, ("cpu", 1, "float32"): 2.0e5,
         ("cpu", 2, "float64"): 2.0e5, ("cpu", 2, "float32"): 1.9e5,
         ("cpu", 3, "float64"): 4.2e4, ("cpu", 3, "float32"): 3.9e4,
         ("cuda", 1, "float64"): 8.6e7, ("cuda", 1, "float32"): 1.8e8,
         ("cuda", 2, "float64"): 8.6e7, ("cuda", 2, "float32"): 1.8e8,
         ("cuda", 3, "float64"): 1.1e7, ("cuda", 3, "float32"): 2.5e7}
CUDA_STEP_FLOOR = 1.5e-3  # s: a small uniform 2D run on an H100 (the double Mach reflection at ny = 70)
SAFE_COPIES = 6           # host copies the "auto" integrator keeps (warpsph.integrators.safe_point)
SAMPLES = (512, 1024)


def device_bytes(solver):
    """Bytes of every Warp array the solver holds (its own, the particles' and the neighbour search's)."""
    import warp as wp

    total, seen = 0, set()
    for obj in (solver.particles, solver, solver.nb):
        for v in vars(obj).values():
            # lists too: the device checkpoint every chunk starts from
            for arr in (v if isinstance(v, (list, tuple)) else [v]):
                # (a view of a packed record's field holds no memory of its own: kernels/records.py)
                if isinstance(arr, wp.array) and id(arr) not in seen and not hasattr(arr, "record"):
                    seen.add(id(arr))
                    total += arr.capacity
    return total


def _subset(scene, k):
    """A copy of `scene` with k of its particles, evenly strided (so every tag keeps its share)."""
    P = scene.particles
    n = len(np.asarray(P["m"]))
    idx = np.unique(np.linspace(0, n - 1, k).astype(np.int64))
    small = copy.copy(scene)
    small.options = copy.deepcopy(scene.options)
    small.particles = {key: (np.asarray(a)[idx] if np.ndim(a) >= 1 and len(a) == n else a) for key, a in P.items()}
    return small


def _build(scene, precision):
    from warpsph.solver import Solver

    s = Solver(scene, device="cpu", precision=precision)
    return device_bytes(s), s.particles.capacity, s


def estimate(scene, device, precision=None):
    """A dict: n, capacity, device_bytes, host_bytes, step_s, steps (at the starting time step), rate and its source, and
    the solver built on the (largest) subset (its stage list is the run's). `device`: a Warp device
    (warpsph.solver.resolve_device)."""
    from warpsph.solver import initial_capacity

    P = scene.particles
    n = len(np.asarray(P["m"]))
    dim = scene.dim
    prec = precision or scene.options.precision
    cap = initial_capacity(scene, n)
    if n <= 2 * SAMPLES[-1]:
        dev_bytes, _, solver = _build(_subset(scene, n), prec)
    else:
        (b1, c1, _), (b2, c2, solver) = (_build(_subset(scene, k), prec) for k in SAMPLES)
        slope = (b2 - b1) / max(c2 - c1, 1)
        dev_bytes = int(b2 + slope * (cap - c2))
    # the host copy of the state (a snapshot's, a kept state's), per particle as the subset's
    part = solver.state_numpy()
    per = sum(np.asarray(a).nbytes for a in part.values() if np.ndim(a) >= 1) / max(solver.particles.n, 1)
    if solver.kdk and "acc" not in part:  # the leapfrog's pending rates join the copy once the run has begun
        per += (dim + 1) * np.dtype(prec).itemsize
    state = int(n * per)
    integrator = scene.options.integrator
    host = state * (1 + (SAFE_COPIES if integrator == "auto" else 0))
    kind = "cuda" if device.is_cuda else "cpu"
    rate = RATES[(kind, dim, prec)]
    step = n / rate
    if kind == "cuda":
        step = max(step, CUDA_STEP_FLOOR)
    steps = _steps(scene)
    return {"n": n, "capacity": cap, "device_bytes": dev_bytes, "host_bytes": host, "step_s": step,
            "steps": steps, "rate": rate, "solver": solver,
            "rate_source": f"{rate:.2g} particle-steps/s recorded for {dim}D {prec} on "
                           f"{'an H100' if kind == 'cuda' else 'one CPU thread'}"}


def _steps(scene):
    """Steps to t_end at the starting time step cfl h / (2 c_max) of the fluid (the flow changes the time step:
    a blast's grows as its centre cools, a shock's heating shrinks it)."""
    P = scene.particles
    tag = np.asarray(P.get("tag", np.zeros(len(P["m"]), dtype=np.int32)))
    fl = tag == 0
    if not fl.any():
        return None
    e = np.asarray(P["e"], dtype=np.float64)[fl]
    g = float(scene.gamma)
    c = np.sqrt(np.maximum(g * (g - 1.0) * e, 0.0))
    try:
        fields, _ = initial_fields(scene, scene.options)  # the solver's own starting h
    except WarpsphError:
        return None
    h = np.asarray(fields["h"], dtype=np.float64)[fl]
    cmax = float(c.max())
    if not cmax > 0:
        return None
    dt = scene.options.cfl * float(h.min()) / (2.0 * cmax)
    return int(math.ceil((scene.t_end - scene.t_start) / dt))


def free_memory(device):
    """Free bytes of the device (CUDA), or the host's available memory (CPU, from /proc/meminfo); None where
    it cannot be read."""
    if device.is_cuda:
        try:
            return int(device.free_memory)
        except Exception:
            return None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    if hasattr(os, "sysconf"):
        try:
            return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError):
            return None
    return None


def _size(b):
    for unit, s in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= s:
            return f"{b / s:.3g} {unit}"
    return f"{b:.0f} B"


# a ceiling on a run's memory per particle of array capacity, device and host together: 3D float64 with
# adaptivity and walls measures about 1 kB on the device, plus the auto integrator's host copies
PLAIN_CEILING = 8192


def plainly_fits(scene, device):
    """True where the run fits the device's free memory with a wide margin even at PLAIN_CEILING bytes a
    particle (plus its neighbour lists where their width is set, kmax): the size estimate (two small solvers
    built on the CPU) can then be skipped at the start of a run. --dry-run always estimates."""
    from warpsph.solver import initial_capacity
    free = free_memory(device)
    if free is None:
        return False
    n = len(np.asarray(scene.particles["m"]))
    per = PLAIN_CEILING + 8 * int(scene.options.kmax or 0)  # neighbour lists of a width set by hand
    return 4 * initial_capacity(scene, n) * per < free


def check_fits(est, device):
    """Refuse (WarpsphError, both figures named) a run whose estimate exceeds the device's free memory. On
    the CPU the device memory is host memory, so both estimates count."""
    free = free_memory(device)
    if free is None:
        return
    need = est["device_bytes"] + (est["host_bytes"] if not device.is_cuda else 0)
    if need > free:
        raise WarpsphError(f"the run needs about {_size(need)} of memory on {device} ({est['n']} particles) but "
                           f"{_size(free)} is free; use fewer particles, --precision float32, or a device with "
                           f"more memory")


def describe(est, device):
    """Lines for --dry-run."""
    steps = est["steps"]
    free = free_memory(device)
    lines = [f"memory     device {_size(est['device_bytes'])} ({est['device_bytes'] / est['n']:.0f} B a particle, "
             f"capacity {est['capacity']}), host {_size(est['host_bytes'])}; free on {device}: "
             f"{_size(free) if free is not None else 'unknown'}",
             f"time       about {1e3 * est['step_s']:.3g} ms a step ({est['rate_source']}; the stages a "
             f"plain fluid step does not have add to it)"]
    if steps:
        lines.append(f"steps      about {steps} at the starting time step (the flow changes it), so about "
                     f"{_duration(steps * est['step_s'])}")
    return lines


def _duration(s):
    if s < 10:
        return f"{s:.2g} s"
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.0f} days"
