"""Particle lattices and the fields of fluid particles: plain and banded (refined) lattices, the inlet's
template layer, and the particle dicts a Scene starts from."""
import math

import numpy as np

from warpsph.errors import WarpsphError


def lattice(lo, hi, dx):
    """Cell-centred lattice points of spacing dx filling the box [lo, hi] (any dim)."""
    axes = []
    for a, b in zip(lo, hi):
        n = int(round((b - a) / dx))
        if n < 1:
            raise WarpsphError(f"lattice box [{a}, {b}] is thinner than one spacing {dx}")
        axes.append(a + (np.arange(n) + 0.5) * dx)
    grids = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grids])


def banded_lattice(lo, hi, dx, refine=1, axis=0, band=None):
    """A cell-centred lattice of spacing dx over the box [lo, hi] whose cells with centre in
    band = (b0, b1) along `axis` are each filled by refine^dim points of spacing dx / refine instead
    (band None: the plain lattice). b0 and b1 should sit on cell faces (lo[axis] + k dx). Returns
    (points, spacing per point). Refining at the inlet a band that adaptivity keeps refined spares the
    flow a split front there."""
    coarse = lattice(lo, hi, dx)
    if band is None:
        return coarse, np.full(len(coarse), float(dx))
    if not (abs(refine - round(refine)) < 1e-9 and round(refine) >= 1):
        raise WarpsphError(f"banded_lattice: refine = {refine} must be a positive integer")
    refine = int(round(refine))
    inb = (coarse[:, axis] > band[0]) & (coarse[:, axis] < band[1])
    ds = dx / refine
    sub = lattice([0.0] * len(lo), [dx] * len(lo), ds) - 0.5 * dx
    fine = (coarse[inb][:, None, :] + sub[None, :, :]).reshape(-1, len(lo))
    pts = np.concatenate([coarse[~inb], fine])
    spacing = np.concatenate([np.full(int((~inb).sum()), dx), np.full(len(fine), ds)])
    return pts, spacing


def refined_band_top(dx, ds_min, body_distance, opts, dim=2):
    """Where a band refined from the inlet should end, as a distance from the wall (or the band's axis):
    the smallest multiple of dx whose first coarse row, half a spacing beyond it, lies far enough out that its
    graded target ds (ds_min + (c_r - 1) (d - body_distance)) does not split it."""
    from warpsph.kernels.adapt import split_factor
    split = split_factor(dim, opts.split_factor, opts.merge_factor)
    d_split = max(0.0, (dx / math.sqrt(split) - ds_min) / (opts.c_r - 1.0))
    return dx * math.ceil((body_distance + d_split - 0.5 * dx) / dx - 1e-9)


def inlet_layer(pts, spacing, x_layer, dx):
    """The inlet template of a (banded) lattice: its points in the column of cells centred on x = x_layer
    (axis 0), as (offset along x, transverse position) rows, with their volumes spacing^dim."""
    col = np.abs(pts[:, 0] - x_layer) < 0.5 * dx - 1e-9 * dx
    t = pts[col].copy()
    t[:, 0] -= x_layer
    return t, spacing[col] ** pts.shape[1], spacing[col]


def fluid_fields(x, rho, e, spacing, eta, v=None, tag=0):
    """Fields of fluid (or inlet, buffer) particles on a lattice of the given spacing, in the layout
    of ghost_fields so the two can be joined: rho, e and tag scalars or per-particle arrays; volume
    spacing^dim, h = eta spacing."""
    x = np.asarray(x, dtype=np.float64)
    n, dim = x.shape

    def per(a, dtype=np.float64):
        return np.broadcast_to(np.asarray(a, dtype=dtype), (n,)).copy()

    rho, e, vol = per(rho), per(e), per(spacing ** dim)
    vel = np.zeros((n, dim)) if v is None else np.broadcast_to(np.asarray(v, dtype=np.float64), (n, dim)).copy()
    return {"x": x, "v": vel, "m": rho * vol, "rho": rho, "e": e, "h": per(eta * spacing),
            "tag": per(tag, np.int32), "wn": np.zeros((n, dim)), "wd": np.zeros(n), "vol": vol}


def join_particles(*parts):
    """One particle dict from several with the same fields (e.g. fluid_fields and ghost_fields)."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
