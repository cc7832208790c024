"""Run under mpiexec (tests/test_mpi.py): each rank's halo against a brute-force search over all particles.

Random particles with random h (a few of five times the rest) in a box periodic along x and open along y,
cut by warpsph.domains; every rank plans its halo, receives the halo's ids, positions and h, builds its
neighbour lists over its own particles and the halo (warpsph.neighbors, as a run does), and checks that
every particle within support x skin x max(h_a, h_b) of one of its own, on any rank, is in its lists.
Exits 1 where any list misses one."""
import sys

import numpy as np
import warp as wp

import warpsph
from warpsph.domains import Decomposition, Halo
from warpsph.kernels.common import SUPPORT
from warpsph.mpi import world
from warpsph.neighbors import NeighborSearch

warpsph.init_warp()
comm = world()
rng = np.random.default_rng(7)
N, skin = 3000, 1.15
domain = ((0.0, 1.0), (0.0, 0.6))
periodic = (True, False)
x = np.column_stack([rng.random(N), 0.6 * rng.random(N)])
# a few particles of 5 times the h: a neighbour is then within their radius but not within its own
h = 0.008 * np.exp(0.5 * rng.random(N))
h[rng.random(N) < 0.03] *= 5.0
ids = np.arange(N)
dec = Decomposition(2, domain, periodic, comm.size)
owner = dec.cut(dec.histogram(x))[dec.codes(x)]
mine = np.nonzero(owner == comm.rank)[0]
halo = Halo(comm, 2, domain, periodic)
R = h[mine] * SUPPORT * skin * 1.001
halo.plan(x[mine], R)
n = len(mine)
cap = N  # room for any halo
X = wp.zeros(cap, dtype=wp.vec2d, device="cpu")
H = wp.zeros(cap, dtype=wp.float64, device="cpu")
I = wp.zeros(cap, dtype=wp.int64, device="cpu")
X.numpy()[:n] = x[mine]
H.numpy()[:n] = h[mine]
I.numpy()[:n] = ids[mine]
halo.exchange([X, H, I], n, lambda k: None)
nh = halo.n_halo
nb = NeighborSearch(2, wp.float64, cap, (1.0, 0.0), (0.0, 0.0), (1.0, 0.6), float(np.median(h)), skin=skin,
                    kmax=512, device="cpu")
nb.update(X, H, n, halo=nh)
st, mc = nb.check()
if comm.any(mc > nb.kmax):
    print(f"rank {comm.rank}: lists of {nb.kmax} overflowed ({mc})", file=sys.stderr)
    sys.exit(1)
got_ids = I.numpy()
listed = nb.pairs_numpy(n)
misses = 0
for a in range(n):
    i = mine[a]
    d = x - x[i]
    d[:, 0] -= np.round(d[:, 0])  # the periodic x axis
    r = np.sqrt((d * d).sum(axis=1))
    want = set(np.nonzero((r < SUPPORT * skin * np.maximum(h, h[i])) & (ids != i))[0].tolist())
    have = set(int(got_ids[b]) for b in listed[a])
    if want != have:
        misses += 1
        if misses == 1:
            print(f"rank {comm.rank}: particle {i} misses {sorted(want - have)[:5]}, extra {sorted(have - want)[:5]}",
                  file=sys.stderr)
total = comm.sum(misses)
halo_total = comm.sum(nh)
if comm.rank == 0:
    print(f"ranks {comm.size}: {N} particles, halo {halo_total} in all, {total} particles with wrong lists")
sys.exit(1 if total else 0)
