"""Time integrators (stage updates), time step bookkeeping and health checks.

TVD Runge-Kutta 2 (Shu & Osher), two evaluations per step (integrator "rk2"):
  u*      = u^n + dt f(u^n)
  u^{n+1} = (u^n + u* + dt f(u*)) / 2
Kick-drift-kick leapfrog, one evaluation per step (integrator "kdk", and "auto", the default, which
redoes a failure with TVD-RK2 from an earlier state: warpsph.integrators.fall_back); the rates of the step's end
are kept for the next step's opening kick, and the velocity-dependent terms (dissipation, the energy
equation) are evaluated with the state predicted to the end of the step:
  v_h = v^n + dt/2 a^n,  E_h = E^n + dt/2 dE^n,  x^{n+1} = x^n + dt v_h
  evaluate a, dE at (x^{n+1}, v_h + dt/2 a^n, E_h + dt/2 dE^n)
  v^{n+1} = v_h + dt/2 a^{n+1},  E^{n+1} = E_h + dt/2 dE^{n+1}
With the total specific energy E = e + v^2/2 as the energy variable, total energy is conserved to
round-off by the integrator; where the thermal energy falls below `dual` times the kinetic energy
(cold, highly supersonic gas) e is integrated itself instead (a dual-energy rule, as in grid codes),
since E - v^2/2 there loses the O(dt^2 |a|^2) of each stage and can turn negative.
The time, step counter and dt live on the device (float64), so a chunk of steps runs without a
host round trip; dt is clamped so that the run lands exactly on the next output time, after
which further steps of the chunk have dt = 0 and change nothing.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import module_name, vec_t
from .layout import BUFFER as TAG_BUFFER, DRIVEN as TAG_DRIVEN, FLUID, INLET as TAG_INLET
# the clock's slots, here for the library's older imports (kernels/layout.py holds them)
from .layout import DT, DT_FLOOR, DT_MAX, DT_PREV, DT_SWITCH, T, T_TARGET  # noqa: F401

# fail record (int32): flag, step, particle index, reason
FAIL_NONE, FAIL_RHO, FAIL_E, FAIL_NAN, FAIL_DT = 0, 1, 2, 3, 4


@functools.lru_cache(maxsize=None)
def integrate_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    inv_dim = 1.0 / dim  # hoisted: in-kernel literal arithmetic is float32
    mod = module_name(f"warpsph_integrate_{dim}d_{dtype.__name__}")

    @wp.func
    def wrap(xi: vec, lo: vec, period: vec):
        for k in range(wp.static(dim)):
            L = period[k]
            if L > dtype(0.0):
                xi[k] = xi[k] - L * wp.floor((xi[k] - lo[k]) / L)
        return xi

    @wp.func
    def shielded(vi: vec, dt: dtype, shield: dtype, wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype),
                 m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), i: int):
        """Transport velocity with the wall shield: the approach towards the nearest wall point is
        cut so that the particle ends this stage no closer than `shield` local spacings to it (or
        stops approaching if it already is). Positions only: momentum and energy are untouched."""
        d = wd[i]
        if d >= dtype(1.0e29):
            return vi
        nrm = wn[i]
        vn = wp.dot(vi, nrm)
        if vn >= dtype(0.0):
            return vi
        spacing = wp.pow(m[i] / rho[i], dtype(inv_dim))
        allow = wp.max(d - shield * spacing, dtype(0.0)) / dt
        if -vn > allow:
            return vi - (vn + allow) * nrm
        return vi

    @wp.func
    def passive_drift(t: int, i: int, dt: dtype, lo: vec, period: vec, x: wp.array(dtype=vec), v: wp.array(dtype=vec)):
        """Non-fluid particles: buffer, inlet and driven particles move with their own velocity, the
        rest (ghosts) stay. True for every non-fluid particle (the caller is then done with it)."""
        if t == TAG_BUFFER or t == TAG_INLET or t == TAG_DRIVEN:
            x[i] = wrap(x[i] + dt * v[i], lo, period)
        return t != FLUID

    @wp.func
    def euler_ve(i: int, dt: dtype, total: int, dual: dtype, acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype),
                 v: wp.array(dtype=vec), e: wp.array(dtype=dtype)):
        """One forward-Euler step of v and e in place (rk2's first stage, the leapfrog's prediction)."""
        vi = v[i]
        ai = acc[i]
        vn = vi + dt * ai
        if total != 0:
            kn = dtype(0.5) * wp.dot(vn, vn)
            et = e[i] + dtype(0.5) * wp.dot(vi, vi) + dt * dedt[i] - kn
            if et < dual * kn:
                # dual energy: thermal << kinetic, integrate e itself (de/dt = dE/dt - v . a)
                et = e[i] + dt * (dedt[i] - wp.dot(vi, ai))
            e[i] = et
        else:
            e[i] = e[i] + dt * dedt[i]
        v[i] = vn

    @wp.kernel(module=mod)
    def save(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype), total: int,
             x0: wp.array(dtype=vec), v0: wp.array(dtype=vec), e0: wp.array(dtype=dtype)):
        # total != 0: the energy variable integrated is E = e + v^2/2 (exactly conservative)
        i = wp.tid()
        x0[i] = x[i]
        v0[i] = v[i]
        if total != 0:
            e0[i] = e[i] + dtype(0.5) * wp.dot(v[i], v[i])
        else:
            e0[i] = e[i]

    @wp.kernel(module=mod)
    def stage1(clock: wp.array(dtype=wp.float64), lo: vec, period: vec,
               tag: wp.array(dtype=wp.int32), acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), total: int,
               dual: dtype, shield: dtype, wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype),
               m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
               x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype)):
        i = wp.tid()
        dt = dtype(clock[DT])
        if dt == dtype(0.0):
            return
        if passive_drift(tag[i], i, dt, lo, period, x, v):
            return
        vt = v[i]
        if shield > dtype(0.0):
            vt = shielded(vt, dt, shield, wn, wd, m, rho, i)
        x[i] = wrap(x[i] + dt * vt, lo, period)
        euler_ve(i, dt, total, dual, acc, dedt, v, e)

    @wp.kernel(module=mod)
    def stage2(clock: wp.array(dtype=wp.float64), lo: vec, period: vec,
               tag: wp.array(dtype=wp.int32), acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), total: int,
               dual: dtype, shield: dtype, wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype),
               m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
               x0: wp.array(dtype=vec), v0: wp.array(dtype=vec), e0: wp.array(dtype=dtype),
               x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype)):
        i = wp.tid()
        dt = dtype(clock[DT])
        if dt == dtype(0.0):
            return
        t = tag[i]
        if t != FLUID and t != TAG_BUFFER and t != TAG_INLET and t != TAG_DRIVEN:
            return
        half = dtype(0.5)
        # x* may have been wrapped across a period: rebuild it next to x0 before averaging
        xs = x[i]
        xo = x0[i]
        for k in range(wp.static(dim)):
            L = period[k]
            if L > dtype(0.0):
                xs[k] = xs[k] - L * wp.round((xs[k] - xo[k]) / L)
        vt = v[i]
        if t == FLUID and shield > dtype(0.0):
            # the shield keeps x* + dt v_t out of the wall; the average with x^n (also outside) is
            # then outside too for a locally flat wall
            vt = shielded(vt, dt, shield, wn, wd, m, rho, i)
        x[i] = wrap(half * (xo + xs + dt * vt), lo, period)
        if t != FLUID:
            return
        vs = v[i]
        ai = acc[i]
        vn = half * (v0[i] + vs + dt * ai)
        if total != 0:
            kn = half * wp.dot(vn, vn)
            En = half * (e0[i] + e[i] + half * wp.dot(vs, vs) + dt * dedt[i])
            et = En - kn
            if et < dual * kn:
                # dual energy (see stage1): e^n = E^n - |v^n|^2 / 2
                en = e0[i] - half * wp.dot(v0[i], v0[i])
                et = half * (en + e[i] + dt * (dedt[i] - wp.dot(vs, ai)))
            e[i] = et
        else:
            e[i] = half * (e0[i] + e[i] + dt * dedt[i])
        v[i] = vn

    @wp.kernel(module=mod)
    def kdk_drift(clock: wp.array(dtype=wp.float64), lo: vec, period: vec,
                  tag: wp.array(dtype=wp.int32), acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), total: int,
                  dual: dtype, shield: dtype, wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype),
                  m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
                  vh: wp.array(dtype=vec), eh: wp.array(dtype=dtype), eh_int: wp.array(dtype=dtype),
                  x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype)):
        """Kick-drift-kick leapfrog, first half: kick by dt/2 with the rates of the last evaluation
        (kept in vh, eh), drift the full step with the half-step velocity, and leave the state
        predicted to the end of the step (v + dt a, E + dt dE/dt) for the one evaluation."""
        i = wp.tid()
        dt = dtype(clock[DT])
        if dt == dtype(0.0):
            return
        if passive_drift(tag[i], i, dt, lo, period, x, v):
            return
        hdt = dtype(0.5) * dt
        vi = v[i]
        ai = acc[i]
        vhalf = vi + hdt * ai
        vt = vhalf
        if shield > dtype(0.0):
            vt = shielded(vt, dt, shield, wn, wd, m, rho, i)
        x[i] = wrap(x[i] + dt * vt, lo, period)
        if total != 0:
            eh[i] = e[i] + dtype(0.5) * wp.dot(vi, vi) + hdt * dedt[i]
            # the internal energy's own half step, for the dual-energy rule of the closing kick
            eh_int[i] = e[i] + hdt * (dedt[i] - wp.dot(vi, ai))
        else:
            eh[i] = e[i] + hdt * dedt[i]
        vh[i] = vhalf
        # the state predicted to the step's end (v + dt a, E + dt dE/dt) for the one evaluation
        euler_ve(i, dt, total, dual, acc, dedt, v, e)

    @wp.kernel(module=mod)
    def kdk_kick(clock: wp.array(dtype=wp.float64), tag: wp.array(dtype=wp.int32), acc: wp.array(dtype=vec),
                 dedt: wp.array(dtype=dtype), total: int, dual: dtype,
                 vh: wp.array(dtype=vec), eh: wp.array(dtype=dtype), eh_int: wp.array(dtype=dtype),
                 v: wp.array(dtype=vec), e: wp.array(dtype=dtype)):
        """Kick-drift-kick leapfrog, closing kick: v = v_half + dt/2 a(end), E likewise; the rates
        stay in acc/dedt for the next step's opening kick."""
        i = wp.tid()
        dt = dtype(clock[DT])
        if dt == dtype(0.0) or tag[i] != FLUID:
            return
        hdt = dtype(0.5) * dt
        ai = acc[i]
        vn = vh[i] + hdt * ai
        if total != 0:
            kn = dtype(0.5) * wp.dot(vn, vn)
            et = eh[i] + hdt * dedt[i] - kn
            if et < dual * kn:
                # dual energy: de/dt = dE/dt - v . a, with v where the rates were evaluated
                et = eh_int[i] + hdt * (dedt[i] - wp.dot(v[i], ai))
            e[i] = et
        else:
            e[i] = eh[i] + hdt * dedt[i]
        v[i] = vn

    @wp.kernel(module=mod)
    def reset_dt(dt_min: wp.array(dtype=dtype), clock: wp.array(dtype=wp.float64)):
        if clock[T] < clock[T_TARGET]:
            dt_min[0] = dtype(1.0e30)

    @wp.kernel(module=mod)
    def choose_dt(dt_min: wp.array(dtype=dtype), clock: wp.array(dtype=wp.float64),
                  fail: wp.array(dtype=wp.int32), step: wp.array(dtype=wp.int64), kdk: int):
        # kdk != 0: the step's one evaluation is at its end, so the switch update spans this step
        dt = wp.float64(dt_min[0])
        dt = wp.min(dt, clock[DT_MAX])
        remaining = clock[T_TARGET] - clock[T]
        if remaining <= wp.float64(0.0) or fail[0] != 0:
            # a no-op step: nothing advances, the switch update waits for the next real step
            clock[DT] = wp.float64(0.0)
            clock[DT_SWITCH] = wp.float64(0.0)
            return
        # the dissipation switch of this step measures the change over the last real step, once
        clock[DT_SWITCH] = clock[DT_PREV]
        clock[DT_PREV] = wp.float64(0.0)
        if dt < clock[DT_FLOOR] and dt < remaining:
            fail[0] = 1
            fail[1] = int(step[0])
            fail[2] = -1
            fail[3] = FAIL_DT
            clock[DT] = wp.float64(0.0)
            clock[DT_SWITCH] = wp.float64(0.0)
            return
        # land on the target exactly; avoid a sliver of a last step
        if dt >= remaining:
            dt = remaining
        elif dt > wp.float64(0.5) * remaining:
            dt = wp.float64(0.5) * remaining
        clock[DT] = dt
        if kdk != 0:
            clock[DT_SWITCH] = dt

    @wp.kernel(module=mod)
    def advance_clock(clock: wp.array(dtype=wp.float64), step: wp.array(dtype=wp.int64)):
        dt = clock[DT]
        if dt > wp.float64(0.0):
            rem = clock[T_TARGET] - clock[T]
            if dt >= rem:
                clock[T] = clock[T_TARGET]
            else:
                clock[T] = clock[T] + dt
            clock[DT_PREV] = dt
            step[0] = step[0] + wp.int64(1)

    @wp.kernel(module=mod)
    def health(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
               rho: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), step: wp.array(dtype=wp.int64),
               fail: wp.array(dtype=wp.int32)):
        i = wp.tid()
        if tag[i] != FLUID:
            return
        reason = int(0)
        ok = wp.isfinite(e[i]) and wp.isfinite(rho[i])
        for k in range(wp.static(dim)):
            ok = ok and wp.isfinite(x[i][k]) and wp.isfinite(v[i][k])
        if not ok:
            reason = FAIL_NAN
        elif not (rho[i] > dtype(0.0)):
            reason = FAIL_RHO
        elif not (e[i] > dtype(0.0)):
            reason = FAIL_E
        if reason != 0:
            if wp.atomic_add(fail, 0, 1) == 0:
                fail[1] = int(step[0])
                fail[2] = i
                fail[3] = reason

    return SimpleNamespace(save=save, stage1=stage1, stage2=stage2, kdk_drift=kdk_drift, kdk_kick=kdk_kick, reset_dt=reset_dt, choose_dt=choose_dt,
                           advance_clock=advance_clock, health=health)


# the status block a chunk's end reads in one host copy (warpsph.driver.sync): the clock, then these slots
STATUS_STEP, STATUS_FAIL, STATUS_NSING, STATUS_NCAP, STATUS_NFAIL, STATUS_NPEN, STATUS_NPROJ, STATUS_GRID, \
    STATUS_MAXCOUNT = 0, 1, 5, 7, 8, 9, 10, 11, 12
STATUS_SIZE = 13


@functools.lru_cache(maxsize=None)
def status_kernel():
    """One thread gathers the clock and the run's counters and flags into one float64 block (every count is
    exact there), so that the end of a chunk costs one host copy instead of ten."""

    @wp.kernel(module=module_name("warpsph_status"))
    def status(clock: wp.array(dtype=wp.float64), step: wp.array(dtype=wp.int64), fail: wp.array(dtype=wp.int32),
               nsing: wp.array(dtype=wp.int32), ncap: wp.array(dtype=wp.int32), nfail: wp.array(dtype=wp.int32),
               npen: wp.array(dtype=wp.int32), nproj: wp.array(dtype=wp.int32), grid: wp.array(dtype=wp.int32),
               maxcount: wp.array(dtype=wp.int32), out: wp.array(dtype=wp.float64)):
        nc = clock.shape[0]
        for k in range(nc):
            out[k] = clock[k]
        out[nc + STATUS_STEP] = wp.float64(step[0])
        for k in range(4):
            out[nc + STATUS_FAIL + k] = wp.float64(fail[k])
        out[nc + STATUS_NSING] = wp.float64(nsing[0])
        out[nc + STATUS_NSING + 1] = wp.float64(nsing[1])
        out[nc + STATUS_NCAP] = wp.float64(ncap[0])
        out[nc + STATUS_NFAIL] = wp.float64(nfail[0])
        out[nc + STATUS_NPEN] = wp.float64(npen[0])
        out[nc + STATUS_NPROJ] = wp.float64(nproj[0])
        out[nc + STATUS_GRID] = wp.float64(grid[0])
        out[nc + STATUS_MAXCOUNT] = wp.float64(maxcount[0])

    return status
