"""Profiles of snapshots against exact solutions: a 1D run's fluid over the scene's region of interest, and the
radial scatter of a 2D or 3D run about the origin (the blast and implosion scenes: Sedov, Noh)."""
import numpy as np

EXACT_KEY = {"rho": "rho", "p": "p", "vx": "u", "vr": "u"}


def profile(x, vals, field, out, title, exact, t, view=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if view is not None:
        keep = (x >= view[0][0]) & (x <= view[0][1])
        x, vals = x[keep], vals[keep]
    o = np.argsort(x)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(x[o], vals[o], ".", ms=3, label="warpsph")
    key = EXACT_KEY.get(field)
    if exact is not None and key is not None:
        xs = np.linspace(x.min(), x.max(), 2000)
        ex = exact(xs, t)
        if key in ex:
            ax.plot(xs, ex[key], "k-", lw=1, label="exact")
    ax.set_xlabel("x")
    ax.set_ylabel(field)
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def radial_profile(x, vals, field, out, title, exact, t):
    """Every fluid particle's value against its distance from the origin, with the scene's exact radial solution
    (rho, p, and the radial velocity vr against u) drawn over it when the scene has one."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = np.asarray(x, dtype=np.float64)
    r = np.linalg.norm(x, axis=1)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(r, vals, ".", ms=2, alpha=0.5, label=f"warpsph ({len(r)} particles)")
    key = EXACT_KEY.get(field)
    if exact is not None and key is not None:
        rs = np.linspace(0.0, r.max(), 2000)
        pts = np.zeros((len(rs), x.shape[1]))
        pts[:, 0] = rs
        ex = exact(pts, t)
        if key in ex:
            ax.plot(rs, ex[key], "k-", lw=1.2, label="exact")
    ax.set_xlabel("r (from the origin)")
    ax.set_ylabel(field)
    ax.set_xlim(0.0, float(r.max()))
    ax.set_title(title + ", radial", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
