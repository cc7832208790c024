"""Recorded launches (warpsph.launches): a replayed command must do what a fresh wp.launch would, whatever changed
between two launches of the same kernel."""
import gc
import weakref

import numpy as np
import warp as wp

from warpsph import launches
from warpsph.launches import launch


@wp.kernel(module="test_launches")
def _axpy(a: wp.array(dtype=wp.float64), x: wp.float64, k: int, out: wp.array(dtype=wp.float64)):
    i = wp.tid()
    out[i] = a[i] * x + wp.float64(k)


def test_replayed_launches_follow_every_change_of_their_inputs():
    a = wp.array(np.arange(8, dtype=np.float64), dtype=wp.float64, device="cpu")
    out = wp.zeros(8, dtype=wp.float64, device="cpu")
    launches._cache.clear()

    def run(arr, x, k, n, dst):
        dst.zero_()
        launch(_axpy, dim=n, inputs=[arr, wp.float64(x), k, dst], device="cpu")
        return dst.numpy()

    ref = np.arange(8.0)
    assert np.array_equal(run(a, 2.0, 1, 8, out), 2 * ref + 1)
    assert np.array_equal(run(a, 3.0, 1, 8, out), 3 * ref + 1)        # a scalar changed
    assert np.array_equal(run(a, 2.0, 1, 8, out), 2 * ref + 1)        # back to a recorded command
    assert np.array_equal(run(a, 2.0, 5, 8, out), 2 * ref + 5)        # an int argument
    got = run(a, 2.0, 1, 3, out)                                      # a smaller launch
    assert np.array_equal(got[:3], 2 * ref[:3] + 1) and not got[3:].any()
    assert np.array_equal(run(a, 2.0, 1, 8, out), 2 * ref + 1)        # and the full one again
    b = wp.array(np.full(8, 10.0), dtype=wp.float64, device="cpu")
    assert np.array_equal(run(b, 2.0, 1, 8, out), np.full(8, 21.0))   # another array
    other = wp.zeros(8, dtype=wp.float64, device="cpu")
    out.zero_()
    assert np.array_equal(run(a, 2.0, 1, 8, other), 2 * ref + 1) and not out.numpy().any()  # another output
    slots = launches._cache[(_axpy, "cpu", None)]
    assert 1 <= len(slots) <= launches.SLOTS
    # a command does not keep the arrays it was recorded with alive, and one recorded with an array the caller
    # dropped never matches again: not a new array (which may take the old one's memory), not a None
    c = wp.array(np.ones(8), dtype=wp.float64, device="cpu")
    run(c, 1.0, 0, 8, out)
    gone = weakref.ref(c)
    del c
    gc.collect()
    assert gone() is None
    d = wp.array(np.full(8, 7.0), dtype=wp.float64, device="cpu")
    assert np.array_equal(run(d, 1.0, 0, 8, out), np.full(8, 7.0))
    dead = [sl for sl in launches._cache[(_axpy, "cpu", None)] if sl.keys[0]() is None]
    assert dead and not launches._same(dead[0].keys, [None, wp.float64(1.0), 0, out])


def test_a_plain_launch_records_nothing():
    """`record=False` (arrays made for the one launch) runs the kernel and keeps no command."""
    launches._cache.clear()
    a = wp.array(np.arange(4, dtype=np.float64), dtype=wp.float64, device="cpu")
    out = wp.zeros(4, dtype=wp.float64, device="cpu")
    launch(_axpy, dim=4, inputs=[a, wp.float64(3.0), 2, out], device="cpu", record=False)
    assert np.array_equal(out.numpy(), 3.0 * np.arange(4.0) + 2.0)
    assert not launches._cache


def test_a_key_gives_each_set_of_arrays_its_own_slots():
    """One gather launched over many particle fields in turn (more than SLOTS sets of arrays) keeps a recorded
    command per field when each launch names its key: recorded once, replayed after, each on its own arrays."""
    launches._cache.clear()
    n_sets = 2 * launches.SLOTS
    src = [wp.zeros(8, dtype=wp.float64, device="cpu") for _ in range(n_sets)]
    dst = [wp.zeros(8, dtype=wp.float64, device="cpu") for _ in range(n_sets)]
    for rep in range(3):
        for i in range(n_sets):
            src[i].fill_(float(i + 10 * rep))
            launch(_axpy, dim=8, inputs=[src[i], wp.float64(2.0), 1, dst[i]], device="cpu", key=f"field{i}")
            assert np.array_equal(dst[i].numpy(), np.full(8, 2.0 * (i + 10 * rep) + 1))
    for i in range(n_sets):
        assert len(launches._cache[(_axpy, "cpu", f"field{i}")]) == 1
    assert (_axpy, "cpu", None) not in launches._cache


def test_reallocated_solver_arrays_are_freed_not_kept_by_recorded_commands():
    """Where the solver reallocates its arrays (a grown particle set, longer neighbour lists, new work arrays) the
    old arrays are freed, not kept alive by the commands recorded with them, and the run goes on recording
    afresh: a run that grows does not keep every earlier size of its arrays."""
    import os

    from tests.conftest import TEST_SCENES
    from warpsph.features import grow
    from warpsph.run import build_scene
    from warpsph.solver import Solver

    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 8, "dim": 2, "amplitude": 0.1, "t_end": 1.0})
    s = Solver(sc, device="cpu")
    s.advance_to(0.02)  # every stage's commands recorded
    old = [weakref.ref(a) for a in (s.particles.x, s.particles.rho, s.nb.nbr_rows, s.C, s.acc)]
    grow(s, 2 * s.particles.capacity)
    gc.collect()
    assert all(r() is None for r in old), [i for i, r in enumerate(old) if r() is not None]
    s.advance_to(0.04)  # and the run goes on, recording afresh
    assert s.time == 0.04
