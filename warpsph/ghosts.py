"""Ghost particles inside bodies: the layer's depth, the ghosts' initial fields, lattice ghosts cut by the walls
(`particles_with_walls`) and, for curved 2D walls, ghosts in layers parallel to the surface (`fitted_ghosts`:
a lattice cut by a curved wall leaves partial rows whose ends disturb the wall pressure where the wall runs
nearly along the rows). Fluid and ghosts taken from one lattice fill space uniformly whatever the wall's angle,
so the summation density next to a wall is as good as in the bulk."""
import math

import numpy as np

from warpsph.errors import WarpsphError
from warpsph.geometry import Polygon
from warpsph.kernels.common import SUPPORT
from warpsph.lattices import fluid_fields, join_particles, lattice


def _edge_frame(V):
    """Edges of a closed counter-clockwise polygon: vectors V[i] -> V[i+1], lengths, outward unit normals."""
    E = np.roll(V, -1, axis=0) - V
    L = np.linalg.norm(E, axis=1)
    return E, L, np.column_stack([E[:, 1], -E[:, 0]]) / L[:, None]


def _edge_samples(starts, E, L, nrm, h, fans=None, reach=0.0):
    """Fine samples of a chain of edges (starts, edge vectors E, lengths L, normals nrm) about h / 8 apart,
    each with its edge's normal. fans: optional boolean per edge; where set, samples at the edge's start
    vertex with the normal turning from the previous edge's to this one's come first, so that the layers
    offset by up to `reach` below a reflex vertex follow the circular arc about it without a gap."""
    fine = max(h / 8.0, 1e-3 * float(L.sum()) / len(L))
    pts, nr = [], []
    for i, (a, e, l, n) in enumerate(zip(starts, E, L, nrm)):
        if fans is not None and fans[i]:
            n0 = nrm[i - 1]
            turn = math.atan2(n0[0] * n[1] - n0[1] * n[0], float(np.dot(n0, n)))
            m = max(1, int(math.ceil(abs(turn) * reach / fine)))
            ang = math.atan2(n0[1], n0[0]) + turn * (np.arange(m) + 0.5) / m
            pts.append(np.broadcast_to(a, (m, 2)))
            nr.append(np.column_stack([np.cos(ang), np.sin(ang)]))
        m = max(1, int(math.ceil(l / fine)))
        t = (np.arange(m) + 0.5) / m
        pts.append(a + t[:, None] * e)
        nr.append(np.broadcast_to(n, (m, 2)))
    return np.vstack(pts), np.vstack(nr)


def _respaced_runs(Q, M, keep, closed, h):
    """The contiguous runs of kept samples Q (with normals M; cyclic when closed), each respaced to points h
    apart by arc length. Returns a list of (points, unit normals)."""
    if not keep.any():
        return []
    if closed and keep.all():
        runs = [np.arange(len(Q))]
    else:
        order = np.arange(len(Q))
        if closed:  # the cyclic order from a dropped sample on, so that no run wraps around the end
            order = np.roll(order, -int(np.argmin(keep)))
        ko = keep[order]
        label = np.cumsum(ko & ~np.concatenate([[False], ko[:-1]]))
        runs = [order[ko & (label == r)] for r in range(1, int(label.max()) + 1)]
    pieces = []
    for run in runs:
        R, N = Q[run], M[run]
        if closed and len(run) == len(Q):
            R, N = np.vstack([R, R[:1]]), np.vstack([N, N[:1]])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(R, axis=0), axis=1))])
        npts = int(round(arc[-1] / h))
        if npts < 1:
            continue
        at = (np.arange(npts) + 0.5) * arc[-1] / npts
        G = np.column_stack([np.interp(at, arc, R[:, 0]), np.interp(at, arc, R[:, 1])])
        nn = np.column_stack([np.interp(at, arc, N[:, 0]), np.interp(at, arc, N[:, 1])])
        pieces.append((G, nn / np.linalg.norm(nn, axis=1)[:, None]))
    return pieces


def fitted_ghosts(walls, spacing, depth):
    """Ghost points in layers that follow the surfaces of 2D polygon bodies: layer k lies at depth
    (k + 1/2) spacing below the surface, its points spaced `spacing` along it by arc length. A
    lattice cut by a curved wall leaves a staircase of partial rows whose ends shift the ghosts'
    volume sum along the wall (on the biconvex airfoil a surface-pressure wiggle of about 15 % of
    the largest |Cp| where the crest is nearly parallel to the rows); these layers have the same
    structure everywhere along the wall. Points nearer another part of the surface than their own
    (inside sharp edges, where the layers of the two sides meet) are dropped, each layer is cut
    there and its pieces are spaced evenly; points of the two sides closer than 3/4 spacing (near
    the bisector of an edge, or across the middle of a thin body) are merged into one. Below a
    reflex vertex (a concave corner of the fluid, as at the foot of a ramp) the layers follow arcs
    about the vertex, which close the gap between the two edges' layers.
    Returns (points, signed distance, outward normal)."""
    if walls.dim != 2:
        raise WarpsphError("fitted ghost layers are built for 2D polygon bodies only; use the lattice ghosts")
    h = float(spacing)
    layers = int(math.ceil(depth / h))
    out = []
    for body in walls.bodies:
        if not isinstance(body, Polygon):
            raise WarpsphError(f"fitted ghost layers need polygon bodies; {body.name!r} is not one")
        V = body.vertices
        E, L, nrm = _edge_frame(V)
        Ep = np.roll(E, 1, axis=0)  # the edge arriving at each vertex
        cross = Ep[:, 0] * E[:, 1] - Ep[:, 1] * E[:, 0]
        reflex = cross < -1e-9 * L * np.roll(L, 1)
        # fine samples of the boundary (an eighth of the layer spacing), with their edge normals, and the
        # turning normals at the reflex vertices
        B, N = _edge_samples(V, E, L, nrm, h, fans=reflex, reach=layers * h)
        for k in range(layers):
            s = (k + 0.5) * h
            Q = B - s * N
            d, _ = walls.query(Q)
            keep = np.abs(d + s) < 0.05 * h  # the own surface is the nearest (to within the sampling near vertices)
            out.extend(G for G, _ in _respaced_runs(Q, N, keep, True, h))
    G = _merge_close(np.vstack(out) if out else np.zeros((0, 2)), 0.75 * h)
    d, n = walls.query(G)
    return G, d, n


def _merge_close(P, r):
    """Replace each pair of points closer than r by their midpoint (where the layers of a body's
    two sides meet near its middle): cells of side r, a point checked against the points of its own
    and the four forward neighbour cells (at most a few per cell at this spacing)."""
    for _ in range(4):  # a merged point may still sit close to a third one: repeat a few times
        if len(P) < 2:
            return P
        c = np.floor(P / r).astype(np.int64)
        c -= c.min(axis=0)
        ny = int(c[:, 1].max()) + 3
        key = (c[:, 0] + 1) * ny + c[:, 1] + 1
        o = np.argsort(key, kind="stable")
        P, key = P[o], key[o]
        ii, jj = [], []
        for off in (0, ny - 1, ny, ny + 1, 1):
            first = np.searchsorted(key, key + off, side="left")
            for slot in range(4):
                j = first + slot + (1 if off == 0 else 0)
                ok = (j < len(P))
                jc = np.minimum(j, len(P) - 1)
                ok &= key[jc] == key + off
                if off == 0:
                    ok &= jc > np.arange(len(P))
                ok &= np.linalg.norm(P[jc] - P, axis=1) < r
                ii.append(np.nonzero(ok)[0])
                jj.append(jc[ok])
        i, j = np.concatenate(ii), np.concatenate(jj)
        if len(i) == 0:
            return P
        # each point in at most one merge this round
        used = np.zeros(len(P), dtype=bool)
        order = np.argsort(np.linalg.norm(P[i] - P[j], axis=1))
        i, j = i[order], j[order]
        first_i = np.unique(i, return_index=True)[1]
        keep_pair = np.zeros(len(i), dtype=bool)
        keep_pair[first_i] = True
        i, j = i[keep_pair], j[keep_pair]
        first_j = np.unique(j, return_index=True)[1]
        i, j = i[first_j], j[first_j]
        ok = ~np.isin(i, j)
        i, j = i[ok], j[ok]
        used[i] = used[j] = True
        mid = 0.5 * (P[i] + P[j])
        P = np.vstack([P[~used], mid])
    return P


def ghost_depth(spacing, eta, margin=1.3):
    """Depth of the ghost layer: the kernel support of a fluid particle at the wall (2 eta spacings)
    with room for compression-free expansion (margin), plus half a spacing."""
    return SUPPORT * eta * spacing * margin + 0.5 * spacing


def ghost_fields(x, dist, normal, spacing, dim, rho, e, eta, fluid_spacing=None):
    """Initial fields of ghost particles at x (state rho, e at rest; volume spacing^dim). Their h
    starts at the fluid's (eta * fluid_spacing); the update then takes it from the fluid."""
    n = len(x)
    vol = np.full(n, spacing ** dim)
    return {"x": x, "v": np.zeros((n, dim)), "m": rho * vol, "rho": np.full(n, rho), "e": np.full(n, e),
            "h": np.full(n, eta * (fluid_spacing or spacing)), "tag": np.full(n, 1, dtype=np.int32), "wn": normal,
            "wd": -dist, "vol": vol}


def particles_with_walls(walls, fluid_lo, fluid_hi, dx, eta, rho, e, v=None, ghost_lo=None, ghost_hi=None,
                         ghost_refine=1):
    """Fluid particles on the cell-centred lattice of [fluid_lo, fluid_hi] outside every body, plus
    ghost particles on the same lattice inside the bodies within the ghost depth (searched over
    [ghost_lo, ghost_hi], by default the fluid box widened by that depth). rho, e: the uniform
    initial state; v: its velocity (default at rest). ghost_refine > 1 puts the ghosts on a lattice
    that many times finer (for flows compressed strongly against a wall, where the fluid's kernel
    would otherwise be narrower than the ghost spacing). Returns the particle dict of a Scene."""
    dim = walls.dim
    depth = ghost_depth(dx, eta)
    fl = np.asarray(fluid_lo, dtype=np.float64)
    fh = np.asarray(fluid_hi, dtype=np.float64)
    pts = lattice(fl, fh, dx)
    # the ghost search box: whole spacings around the fluid box, so both lattices coincide
    k = int(np.ceil(depth / dx))
    gl = fl - k * dx if ghost_lo is None else fl - np.ceil((fl - np.asarray(ghost_lo)) / dx) * dx
    gh_ = fh + k * dx if ghost_hi is None else fh + np.ceil((np.asarray(ghost_hi) - fh) / dx) * dx
    dg = dx / int(ghost_refine)
    gpts = lattice(gl, gh_, dg)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    _, ghost, gd, gn = walls.split(gpts, dg, depth)
    F, G = pts[fluid], gpts[ghost]
    g = ghost_fields(G, gd[ghost], gn[ghost], dg, dim, rho, e, eta, fluid_spacing=dx)
    return join_particles(fluid_fields(F, rho, e, dx, eta, v), g)
