"""Runs on several processes: MPI through mpi4py (the optional extra, `pip install -e ".[mpi]"`).

`mpirun -n R warpsph run SCENE ...` starts R processes; `world()` finds that it was started so (the launcher's
environment says how many processes there are) and returns a `Comm` over them, or None on one process, where
mpi4py is never imported and nothing changes. Each rank owns the particles of its part of the domain and sees
the others' particles near it as a halo (warpsph.domains). The reductions a run needs (the time step, the
health flags, the totals) are here, in the few shapes the solver uses.
"""
import os
import sys

import numpy as np

from warpsph.errors import WarpsphError

# how the common launchers tell a process how many there are (MPICH / Intel MPI / MVAPICH: PMI_SIZE;
# Open MPI: OMPI_COMM_WORLD_SIZE)
SIZE_VARS = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MV2_COMM_WORLD_SIZE", "PMIX_SIZE")


def launched_size():
    """The number of processes the MPI launcher started (1 when not started by one)."""
    for k in SIZE_VARS:
        v = os.environ.get(k, "")
        if v.strip().isdigit():
            return int(v)
    return 1


class Comm:
    """The run's communicator (mpi4py's COMM_WORLD) with the reductions the solver needs."""

    def __init__(self, comm):
        from mpi4py import MPI
        self.MPI = MPI
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.local_rank = comm.Split_type(MPI.COMM_TYPE_SHARED).Get_rank()
        self.stats = {"exchanges": 0, "exchange_s": 0.0, "plan_s": 0.0, "halo": 0}

    # collective reductions of host values
    def _reduce(self, x, op):
        if isinstance(x, np.ndarray):  # element by element, through a buffer
            x = np.ascontiguousarray(x)
            out = np.empty_like(x)
            self.comm.Allreduce(x, out, op=op)
            return out
        return self.comm.allreduce(x, op=op)

    def min(self, x):
        return self._reduce(x, self.MPI.MIN)

    def max(self, x):
        return self._reduce(x, self.MPI.MAX)

    def sum(self, x):
        return self._reduce(x, self.MPI.SUM)

    def any(self, flag):
        return bool(self.comm.allreduce(1 if flag else 0, op=self.MPI.MAX))

    def allgather(self, obj):
        return self.comm.allgather(obj)

    def alltoall(self, objs):
        return self.comm.alltoall(objs)

    def gather(self, obj):
        return self.comm.gather(obj, root=0)

    def bcast(self, obj):
        return self.comm.bcast(obj, root=0)

    def barrier(self):
        self.comm.Barrier()

    def abort(self, code):
        self.comm.Abort(int(code))


_WORLD = []


def world():
    """The communicator of an MPI run of more than one process, or None (one process: MPI is not touched)."""
    if _WORLD:
        return _WORLD[0]
    n = launched_size()
    comm = None
    if n > 1:
        try:
            from mpi4py import MPI
        except ImportError as exc:
            raise WarpsphError(f"started by an MPI launcher as {n} processes, but mpi4py cannot be imported "
                               f"({exc}); install the MPI extra: pip install -e \".[mpi]\"") from None
        comm = Comm(MPI.COMM_WORLD)
    _WORLD.append(comm)
    return comm


def library_text():
    """`warpsph info`'s MPI line: the MPI library, or why there is none."""
    try:
        from mpi4py import MPI
    except ImportError:
        return "mpi        not installed (pip install -e \".[mpi]\" for mpirun -n R warpsph run ...)"
    lib = MPI.Get_library_version().strip().splitlines()[0].strip()
    c = world()
    ranks = f"{c.size} ranks, this is rank {c.rank}" if c is not None else "1 rank (not started by mpirun)"
    return f"mpi        {lib}; mpi4py {__import__('mpi4py').__version__}; {ranks}"


def rank_device(device, comm):
    """On CUDA each rank takes the GPU local_rank % (GPUs on its node); a named GPU (cuda:1) is kept."""
    if comm is None or device is None or str(device) != "cuda":
        return device
    import warp as wp
    n = wp.get_cuda_device_count()
    return f"cuda:{comm.local_rank % max(n, 1)}"


def fail_all(comm, message, code=2):
    """A rank's error ends every rank: print it (with the rank) and abort the run, so none of them waits
    forever in a collective the failed rank will never join."""
    print(f"warpsph: error: (rank {comm.rank} of {comm.size}) {message}", file=sys.stderr, flush=True)
    comm.abort(code)
