import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import warp as wp  # noqa: E402

import warpsph  # noqa: E402

warpsph.quiet_warp()
wp.init()

SCENES = os.path.join(ROOT, "scenes")
TEST_SCENES = os.path.join(ROOT, "tests", "scenes")


def lattice(dim, n, L=1.0, jitter=0.0, seed=0, lo=0.0):
    """n^dim particles at cell centres of [lo, lo+L)^dim, optionally jittered by jitter * spacing."""
    dx = L / n
    axes = [lo + (np.arange(n) + 0.5) * dx for _ in range(dim)]
    grid = np.meshgrid(*axes, indexing="ij")
    x = np.column_stack([g.ravel() for g in grid])
    if jitter:
        rng = np.random.default_rng(seed)
        x = x + jitter * dx * rng.uniform(-1.0, 1.0, size=x.shape)
    return x, dx


@pytest.fixture(scope="session")
def cpu():
    return wp.get_device("cpu")
