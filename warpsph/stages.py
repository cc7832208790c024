"""The stages of an evaluation, one small function each, and the stage lists a solver builds once from its
scene's features.

An evaluation (the right-hand side at the current state) is
  neighbours (cell sort + lists) -> density (Newton for h, summation density) [-> h envelope]
  [-> driven boundary state] [-> walls: ghost state, wall distance] [-> prune lists]
  -> gradients (MI1 C, dv, de; EOS; dissipation switch; Hessians when the reconstruction is quadratic)
  -> forces (MI1 momentum and energy, dissipation, the dt limit).
Each stage function takes the solver (which holds the arrays) and the evaluation's flags, `Eval`, and launches
its kernels with their inputs and outputs named in order. `evaluation_stages(solver)` returns the list for a
scene; `evaluate` runs it, and `--dry-run` prints the names of the same list, so the description cannot drift
from what runs.
"""
from collections import namedtuple

import warp as wp

from warpsph.launches import launch

Stage = namedtuple("Stage", "name run")
# the order in which the features' stages join: in an evaluation the driven boundary's state comes before the
# ghosts (which read it); after a step, shifting moves particles before the open and driven boundaries retag
# them; between chunks, adaptivity comes first, on the neighbour lists of the chunk's last evaluation (outflow,
# inflow and the driven layers' refill change the particle set after it)
EVAL_ORDER = ("driven", "walls")
AFTER_ORDER = ("adaptivity", "open", "driven")
PASS_ORDER = ("adaptivity", "open", "driven")
# want_dt: 0 none, 1 this evaluation sets the next dt, 2 the leapfrog's (see kernels/forces.py mi1);
# switch: update the dissipation switch; rebuild: fresh neighbour lists; init_switch: the switch's first value
Eval = namedtuple("Eval", "want_dt switch rebuild init_switch")


def neighbours(s, ev):
    if ev.rebuild:
        s.update_lists(reuse=s.reuse_lists)


def halo_state(s, ev):
    """Several ranks: the halo afresh (where the lists are rebuilt) and its particles' state."""
    from warpsph.domains import Reserve, plan_halo
    p = s.particles
    names = [(p, f) for f in p.state_fields]
    reserve = None
    if ev is None or ev.rebuild:
        plan_halo(s)
        reserve = Reserve(s, names)
    s.halo.exchange([getattr(o, f) for o, f in names], p.n, reserve)


def halo_density(s, ev):
    """Several ranks: the halo's h and density, as their owners solved them."""
    p = s.particles
    s.halo.exchange([p.h, p.rho, s.numden], p.n)


def halo_driven(s, ev):
    """Several ranks: the halo's driven layers in the state their owners set (rho, v, e, m)."""
    p = s.particles
    s.halo.exchange([p.v, p.e, p.rho, p.m], p.n)


def halo_ghosts(s, ev):
    """Several ranks: the halo's ghosts as their owners mirrored them, and the fluid's wall distances."""
    p = s.particles
    s.halo.exchange([p.v, p.e, p.m, p.rho, p.h, p.vol, p.wn, p.wd], p.n)


def halo_gradients(s, ev):
    """Several ranks: the halo's correction matrices, gradients, EOS and switch, as their owners found them."""
    p = s.particles
    arrays = [s.C, s.dv, s.de, p.div_v, p.p, p.cs, p.alpha]
    if s.opts.reconstruction > 1:
        arrays += [s.ddv, s.dde]
    s.halo.exchange(arrays, p.n)


def reach(s):
    """The density kernels' last two inputs: the largest h each kept list holds and 1 with list reuse; else h at
    the evaluation's start times the skin (an unused array and 0)."""
    return (s.nb.reach, 1) if s.nb.reuse else (s.hlim, 0)


def density(s, ev=None):
    """Newton iterations for h on the number density (Hopkins), then the summation density at that h."""
    p, o, dev = s.particles, s.opts, s.device
    launch(s.kd.copy_h, dim=p.n, inputs=[p.h, p.tag, s.hlim, s.conv], device=dev)
    iters = o.h_iterations
    count_ghost_volume = 1 if (o.ghost_volume_count and s.walls is not None) else 0
    for it in range(iters):
        final = 1 if (it == iters - 1) else 0
        launch(s.kd.newton, dim=p.n,
               inputs=[p.x, p.m, s.nb.nbr, s.nb.count, s.period, s.dtype(o.eta), s.hlim, s.dtype(o.skin),
                       s.dtype(o.h_tol), final, s.clock, s.dtype(s.h_cap), s.ncap, count_ghost_volume, p.tag, p.vol,
                       p.h, p.rho, s.numden, s.conv, s.nfail, *reach(s)], device=dev)


def h_envelope(s, ev=None):
    """The upper envelope of h over the fluid neighbours, then the density at that h (kernels/density.py).
    Not while the initial h is solved: the Newton passes there must converge from the envelope-free h."""
    if not s._initialised:
        return
    p, o, dev = s.particles, s.opts, s.device
    src, dst = p.h, s._h_env
    for k in range(o.h_envelope_passes):
        if k and s.comm is not None:
            s.halo.exchange([src], p.n)  # the halo's envelope of the pass before, as its owners found it
        launch(s.kd.envelope, dim=p.n, inputs=[p.x, src, s.nb.nbr, s.nb.count, s.period, s.dtype(o.h_envelope),
                                               s.hlim, s.dtype(o.skin), s.dtype(s.h_cap), p.tag, dst, *reach(s)],
               device=dev)
        src, dst = dst, src
    if src is not p.h:
        wp.copy(p.h, src, count=p.n)
    launch(s.kd.rho_at_h, dim=p.n, inputs=[p.x, p.m, p.h, s.nb.nbr, s.nb.count, s.period, p.tag, p.rho, s.numden],
           device=dev)
    if s.comm is not None:
        halo_density(s, ev)


def prune(s, ev):
    p = s.particles
    s.nb.prune(p.x, p.h, p.n)


def gradients(s, ev):
    """MI1's correction matrix C, the velocity and energy gradients, the EOS, the dissipation switch and (with
    the quadratic reconstruction) the Hessian fit."""
    p, o = s.particles, s.opts
    do_sw = 2 if ev.init_switch else (1 if (ev.switch and o.switch) else 0)
    if s.force_pass == "packed":  # the records' heads, which the pass reads of every neighbour
        launch(s.krec.pack_head, dim=p.n + s.n_halo, inputs=[p.x, p.h, p.v, p.rho, p.m, p.e, s.rec], device=s.device)
    launch(s.kg.first, dim=p.n,
           inputs=[p.x, p.v, p.e, p.m, p.rho, p.h, s.nb.nbr, s.nb.count, s.period, s.dtype(s.scene.gamma),
                   s.C, s.dv, s.de, p.div_v, p.p, p.cs, s.ddv, s.dde, s.nsing,
                   do_sw, s.clock, s.s_prev, p.alpha, s.dtype(o.alpha_min), s.dtype(o.alpha_max), s.dtype(o.l0),
                   s.dtype(o.l1), s.dtype(o.decay), s.rec],
           device=s.device)


def forces(s, ev):
    """MI1's momentum and energy rates with the reconstructed dissipation, and the next dt's limit."""
    p, o = s.particles, s.opts
    want_dt = ev.want_dt
    if want_dt:
        launch(s.ki.reset_dt, dim=1, inputs=[s.dt_min, s.clock], device=s.device)
    if s.force_pass != "half":
        gather_forces(s, want_dt, s.acc, s.dedt)
        return
    # the CPU runs a kernel on one thread: each pair once, added to both sides (kernels/forces_half.py)
    launch(s.kh.mi1_zero, dim=p.n, inputs=[int(want_dt), s.clock, s.acc, s.dedt, s.vsig], device=s.device)
    launch(s.kh.mi1_half, dim=p.n,
           inputs=[p.x, p.v, p.e, p.m, p.rho, p.h, p.p, p.cs, p.alpha, s.C, s.dv, s.de, s.ddv, s.dde,
                   s.nb.nbr, s.nb.count, s.period, p.n, s.dtype(o.beta), s.dtype(o.alpha_u), s.dtype(o.eps),
                   s.dtype(o.eta_crit), s.dtype(o.eta_fold), int(want_dt), s.clock, p.tag, s.acc, s.dedt, s.vsig],
           device=s.device)
    launch(s.kh.mi1_finish, dim=p.n,
           inputs=[p.v, p.h, p.cs, s.dtype(o.cfl), s.dtype(o.dv_cfl), int(want_dt), s._total, s.clock, p.tag,
                   s.acc, s.dedt, s.vsig, s.dt_min], device=s.device)


def gather_forces(s, want_dt, acc, dedt):
    """CUDA's force pass (one thread per particle, gathering every pair it lists) into acc and dedt; with
    force_pass "packed" from the neighbour records, packed first for the particles and the halo."""
    p, o = s.particles, s.opts
    if s.force_pass == "packed":
        launch(s.krec.pack, dim=p.n + s.n_halo,
               inputs=[p.x, p.h, p.v, p.rho, p.m, p.e, p.p, p.cs, s.C, s.de, s.dde, p.alpha, s.rec], device=s.device)
    launch(s.kf.mi1, dim=p.n,
           inputs=[p.x, p.v, p.e, p.m, p.rho, p.h, p.p, p.cs, p.alpha, s.C, s.dv, s.de,
                   s.ddv, s.dde, s.nb.nbr, s.nb.count, s.period,
                   s.dtype(o.beta), s.dtype(o.alpha_u), s.dtype(o.eps), s.dtype(o.eta_crit),
                   s.dtype(o.eta_fold), s.dtype(o.cfl), s.dtype(o.dv_cfl), int(want_dt), s._total, s.clock,
                   p.tag, acc, dedt, s.dt_min, s.rec], device=s.device)


def evaluation_stages(s):
    """The evaluation's stages for this solver's scene, in launch order (built once)."""
    halo = s.comm is not None
    st = ([Stage("halo: plan, state", halo_state)] if halo else []) + [
        Stage("neighbours", neighbours), Stage("density", density)]
    if halo:
        st.append(Stage("halo: h, rho", halo_density))
    if s.opts.h_envelope > 0:
        st.append(Stage("h envelope, density at it", h_envelope))
    for name in EVAL_ORDER:
        if name in s.features:
            st += s.features[name].evaluation_stages()
    if halo and "driven" in s.features:
        st.insert(st.index(next(x for x in st if x.name == "driven boundary")) + 1,
                  Stage("halo: driven layers", halo_driven))
    if halo and "walls" in s.features:
        st.append(Stage("halo: ghosts", halo_ghosts))
    if s.opts.prune:
        st.append(Stage("prune lists", prune))
    st.append(Stage("gradients+hessian" if s.opts.reconstruction > 1 else "gradients", gradients))
    if halo:
        st.append(Stage("halo: gradients", halo_gradients))
    st.append(Stage("forces", forces))
    return st


def after_step_stages(s):
    """What runs after each step's update, before the clock advances (the features' own stages)."""
    st = []
    for name in AFTER_ORDER:
        if name in s.features:
            st += s.features[name].after_step_stages()
    return st


def evaluate(s, want_dt, switch, rebuild=True, init_switch=False):
    ev = Eval(want_dt, switch, rebuild, init_switch)
    for stage in s.evaluation:
        stage.run(s, ev)


def reorder(s):
    """Sort the particles by cell (memory order follows space), with the work arrays that travel along."""
    p = s.particles
    s.nb.sort(p.x, p.h, p.n)
    p.permute(s.nb.idx, extra=s.carried(), spare=lambda o, n: spare(s, o, n))
    s.nb.mark_sorted(p.n)
    s.n_halo = 0  # the slots after the live ones were cleared: the next evaluation plans the halo afresh


def spare(s, obj, name):
    """The device checkpoint's copy of obj.name, for a reorder or compaction to gather into, once the checkpoint's
    chunk was accepted (nothing rolls back to it then; the next chunk takes a new one); None before."""
    if not s._ckpt_spent or s._ckpt is None or s._ckpt_cap != s.particles.capacity:
        return None
    a = s._ckpt_of.get((id(obj), name))
    if a is None:
        return None
    held = getattr(obj, name)
    return a if a.shape == held.shape and a.dtype == held.dtype else None
