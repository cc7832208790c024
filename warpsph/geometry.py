"""Rigid bodies: an interval in 1D, a closed polygon in 2D, a closed triangle mesh in 3D, the shapes that build
them, and `Walls`, the bodies of a scene.

Straight domain walls are bodies too (a rectangle or an interval beyond the domain edge). Bodies must not
overlap one another. `Walls` answers signed-distance queries (negative inside a body) with the same Warp
function the solver uses on the device, and splits a lattice into fluid particles (outside every body) and
ghost particles (inside, within a layer `depth` of the surface).
"""
import math

import numpy as np
import warp as wp

from warpsph.errors import WarpsphError
from warpsph.kernels.common import vec_t
from warpsph.launches import launch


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

    def bounds(self):
        """The bodies' bounding box: (lo, hi), dim coordinates each."""
        if self.dim == 3:
            pts = self.mesh_vertices
        elif self.dim == 2:
            pts = self.segments.reshape(-1, 2)  # rows (ax, ay, bx, by)
        else:
            pts = self.segments[:, :2].reshape(-1, 1)  # rows (a, b, 0, 0)
        return pts.min(axis=0), pts.max(axis=0)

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
        launch(k.classify, dim=len(pts), inputs=[x, seg, nseg, mesh, float(max_dist), dist, nrm], device=dev,
               record=False)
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


def mesh_section(vertices, faces, axis, value):
    """The closed loops (in the plane's two other coordinates) where the plane x[axis] = value cuts a closed
    triangle mesh."""
    keep = [a for a in range(3) if a != axis]
    tri = vertices[faces]
    sd = tri[:, :, axis] - value
    segs = []
    for t, d in zip(tri, sd):
        pts = []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            if (d[i] < 0) != (d[j] < 0):
                w = d[i] / (d[i] - d[j])
                pts.append(t[i] + w * (t[j] - t[i]))
        if len(pts) == 2:
            segs.append((pts[0][keep], pts[1][keep]))
    if not segs:
        return []
    scale = max(float(np.ptp(vertices)), 1e-300)
    key = (lambda q: (round(q[0] / scale, 9), round(q[1] / scale, 9)))
    ends = {}
    for k, (a, b) in enumerate(segs):
        ends.setdefault(key(a), []).append(k)
        ends.setdefault(key(b), []).append(k)
    used, loops = set(), []
    for start in range(len(segs)):
        if start in used:
            continue
        used.add(start)
        loop = [segs[start][0], segs[start][1]]
        while True:
            nxt = [k for k in ends.get(key(loop[-1]), []) if k not in used]
            if not nxt:
                break
            k = nxt[0]
            used.add(k)
            a, b = segs[k]
            loop.append(b if key(a) == key(loop[-1]) else a)
        if len(loop) > 3:
            loops.append(np.asarray(loop))
    return loops
