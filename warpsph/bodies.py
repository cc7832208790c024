"""Rigid bodies and their ghost particles.

A body is a closed region: an interval in 1D, a closed polygon in 2D, a closed triangle mesh in 3D.
Straight domain walls are bodies too (a rectangle or an interval beyond the domain edge). Bodies
must not overlap one another.

`Walls` gathers the bodies of a scene, answers signed-distance queries (negative inside a body)
with the same Warp function the solver uses on the device, and splits a lattice into fluid
particles (outside every body) and ghost particles (inside, within a layer `depth` of the surface).
Fluid and ghosts taken from one lattice fill space uniformly whatever the wall's angle, so the
summation density next to a wall is as good as in the bulk. For curved 2D walls `fitted_ghosts`
lays the ghosts in layers parallel to the surface instead (a lattice cut by a curved wall leaves
partial rows whose ends disturb the wall pressure where the wall runs nearly along the rows).
"""
import math

import numpy as np
import warp as wp

from warpsph.errors import WarpsphError
from warpsph.kernels.common import SUPPORT, vec_t


class Interval:
    """1D body [a, b] (either end may be infinite-like, e.g. 1e9)."""
    dim = 1

    def __init__(self, a, b, name="interval"):
        a, b = float(a), float(b)
        if not b > a:
            raise WarpsphError(f"interval body needs a < b, got [{a}, {b}]")
        self.a, self.b, self.name = a, b, name

    def segments(self):
        return np.array([[self.a, self.b, 0.0, 0.0]])


class Polygon:
    """2D body: a closed polygon given by its vertices (either orientation; stored counter-clockwise)."""
    dim = 2

    def __init__(self, vertices, name="polygon"):
        v = np.asarray(vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise WarpsphError(f"polygon {name!r} needs at least 3 vertices as (x, y) pairs; got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise WarpsphError(f"polygon {name!r} has non-finite vertices")
        if np.allclose(v[0], v[-1]):
            v = v[:-1]
        area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
        if abs(area) <= 0:
            raise WarpsphError(f"polygon {name!r} has zero area")
        if area < 0:
            v = v[::-1].copy()
        self.vertices, self.name, self.area = v, name, abs(area)

    def segments(self):
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        return np.hstack([a, b])

    def contains(self, pts):
        """Even-odd point-in-polygon test (NumPy, for checks)."""
        pts = np.asarray(pts, dtype=np.float64)
        x, y = pts[:, 0], pts[:, 1]
        inside = np.zeros(len(pts), dtype=bool)
        for (ax, ay, bx, by) in self.segments():
            cross = (ay > y) != (by > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = ax + (y - ay) * (bx - ax) / (by - ay)
            inside ^= cross & (x < xc)
        return inside


class TriMesh:
    """3D body: a closed, consistently oriented triangle mesh (outward normals)."""
    dim = 3

    def __init__(self, vertices, faces, name="mesh"):
        self.vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(faces, dtype=np.int32).reshape(-1, 3)
        self.name = name
        if len(self.faces) == 0:
            raise WarpsphError(f"mesh {name!r} has no faces")
        if self.faces.min() < 0 or self.faces.max() >= len(self.vertices):
            raise WarpsphError(f"mesh {name!r}: face indices out of range")
        # orient outwards: the signed volume must be positive
        v = self.vertices[self.faces]
        vol = np.sum(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2]))) / 6.0
        if vol < 0:
            self.faces = self.faces[:, ::-1].copy()

    @classmethod
    def from_file(cls, path, name=None):
        try:
            import pyvista as pv
        except ImportError:
            raise WarpsphError("reading a mesh file needs PyVista: pip install -e '.[render]'") from None
        try:
            surf = pv.read(path).extract_surface().triangulate().clean()
        except Exception as exc:
            raise WarpsphError(f"could not read mesh {path!r}: {exc}") from None
        faces = surf.faces.reshape(-1, 4)[:, 1:]
        return cls(np.asarray(surf.points), faces, name or path)


# ---------------------------------------------------------------- 2D shape helpers
def rectangle(lo, hi, name="rectangle"):
    (x0, y0), (x1, y1) = lo, hi
    return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], name)


def ramp(x_corner, angle_deg, x_start, x_end, depth, name="ramp"):
    """A flat wall y = 0 from x_start to x_corner, then a ramp rising at angle_deg up to x_end;
    the body is everything below, down to y = -depth (a compression corner's floor)."""
    t = math.tan(math.radians(angle_deg))
    return Polygon([(x_start, -depth), (x_end, -depth), (x_end, (x_end - x_corner) * t), (x_corner, 0.0),
                    (x_start, 0.0)], name)


def circle(center, radius, n=256, name="circle"):
    th = np.linspace(0.0, 2.0 * math.pi, int(n), endpoint=False)
    return Polygon(np.column_stack([center[0] + radius * np.cos(th), center[1] + radius * np.sin(th)]), name)


def biconvex(chord=1.0, thickness=0.1, alpha_deg=0.0, leading_edge=(0.0, 0.0), n=400, name="biconvex"):
    """Symmetric biconvex (circular-arc) airfoil of the given chord and thickness ratio, pitched
    nose-up by alpha_deg about its leading edge."""
    if not (0 < thickness < 1):
        raise WarpsphError(f"airfoil thickness ratio must lie in (0, 1), got {thickness}")
    c, tc = float(chord), float(thickness)
    # circular arc through (0, 0), (c, 0) with height tc c / 2 at mid-chord
    hm = 0.5 * tc * c
    R = (0.25 * c * c + hm * hm) / (2.0 * hm)
    xs = 0.5 * c * (1.0 - np.cos(np.linspace(0.0, math.pi, int(n) // 2 + 1)))  # cosine spacing
    yu = np.sqrt(np.maximum(R * R - (xs - 0.5 * c) ** 2, 0.0)) - (R - hm)
    yu[0] = yu[-1] = 0.0
    upper = np.column_stack([xs, yu])[::-1]           # trailing edge -> leading edge
    lower = np.column_stack([xs[1:-1], -yu[1:-1]])    # leading edge -> trailing edge (open ends)
    pts = np.vstack([upper, lower])
    a = -math.radians(alpha_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    pts = pts @ rot.T + np.asarray(leading_edge, dtype=np.float64)
    return Polygon(pts, name)


def sphere(center=(0.0, 0.0, 0.0), radius=1.0, subdivisions=3, name="sphere"):
    """3D body: an icosphere (20 4^k triangles) of the given centre and radius."""
    t = (1.0 + 5 ** 0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, dtype=np.float64) / np.linalg.norm(p) for p in v]
    faces = list(f)
    for _ in range(int(subdivisions)):
        cache = {}

        def mid(i, j):
            key = (min(i, j), max(i, j))
            if key not in cache:
                m = verts[i] + verts[j]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    V = np.asarray(verts) * float(radius) + np.asarray(center, dtype=np.float64)
    return TriMesh(V, np.asarray(faces), name)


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


class Walls:
    """The bodies of a scene. slip: free-slip walls (default) or no-slip."""

    def __init__(self, bodies, dim, slip=True):
        bodies = list(bodies)
        if not bodies:
            raise WarpsphError("Walls needs at least one body")
        for b in bodies:
            if b.dim != dim:
                raise WarpsphError(f"body {b.name!r} is {b.dim}D but the scene is {dim}D")
        self.bodies, self.dim, self.slip = bodies, int(dim), bool(slip)
        self.segments = (np.vstack([b.segments() for b in bodies]) if dim < 3 else np.zeros((1, 4)))
        if dim == 3:
            self.mesh_vertices = np.vstack([b.vertices for b in bodies])
            offs = np.cumsum([0] + [len(b.vertices) for b in bodies[:-1]])
            self.mesh_faces = np.vstack([b.faces + o for b, o in zip(bodies, offs)])
        self._dev = {}

    def subset(self, names):
        """The Walls of the bodies named in `names` (a comma-separated string or a list), same dim and slip."""
        want = [n.strip() for n in names.split(",")] if isinstance(names, str) else list(names)
        want = [n for n in want if n]
        have = [b.name for b in self.bodies]
        bad = [n for n in want if n not in have]
        if bad or not want:
            raise WarpsphError(f"no body named {', '.join(map(repr, bad)) or repr(names)}; the bodies are {have}")
        return Walls([b for b in self.bodies if b.name in want], self.dim, self.slip)

    def device_data(self, device):
        """(segments array, nseg, mesh id, keep-alive) on a Warp device."""
        key = str(device)
        if key not in self._dev:
            seg = wp.array(self.segments, dtype=wp.vec4d, device=device)
            mesh = None
            if self.dim == 3:
                mesh = wp.Mesh(points=wp.array(self.mesh_vertices, dtype=wp.vec3, device=device),
                               indices=wp.array(self.mesh_faces.ravel(), dtype=wp.int32, device=device))
            nseg = 0 if self.dim == 3 else len(self.segments)
            self._dev[key] = (seg, nseg, wp.uint64(mesh.id) if mesh else wp.uint64(0), mesh)
        return self._dev[key]

    def query(self, points, max_dist=1.0e6, device="cpu"):
        """Signed distance (negative inside a body) and outward normal of the nearest surface point.
        In 3D, points farther than max_dist from every surface get distance 1e30."""
        from warpsph.kernels.walls import wall_kernels
        pts = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        dev = wp.get_device(device)
        k = wall_kernels(self.dim, wp.float64, "cubic")
        vec = vec_t(self.dim, wp.float64)
        seg, nseg, mesh, _keep = self.device_data(dev)
        x = wp.array(pts, dtype=vec, device=dev)
        dist = wp.zeros(len(pts), dtype=wp.float64, device=dev)
        nrm = wp.zeros(len(pts), dtype=vec, device=dev)
        wp.launch(k.classify, dim=len(pts), inputs=[x, seg, nseg, mesh, float(max_dist), dist, nrm], device=dev)
        return dist.numpy(), nrm.numpy().reshape(-1, self.dim)

    def nearest(self, point):
        """(name, signed distance) of the body nearest to one point (negative inside it)."""
        best = (None, math.inf)
        for b in self.bodies:
            d, _ = Walls([b], self.dim, self.slip).query(np.asarray(point, dtype=np.float64).reshape(1, self.dim))
            if abs(d[0]) < abs(best[1]):
                best = (b.name, float(d[0]))
        return best

    def split(self, points, spacing, depth):
        """Split candidate points into fluid (outside every body) and ghosts (inside, at most depth
        below the surface). Returns (fluid_mask, ghost_mask, distance, normal)."""
        d, n = self.query(points)  # no distance limit: deep interior points must read as inside
        fluid = d >= 0.0
        ghost = (d < 0.0) & (d > -depth)
        return fluid, ghost, d, n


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
