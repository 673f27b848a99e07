"""The event loop and the whole-system operations around it (initialise, re-base, rescale).

Engine time ``t`` runs from the last re-basing; true time = ``base + S t`` where S is the
cumulative velocity rescaling factor (engine velocities are S × true velocities). The kernels
take the engine state as the named groups of :mod:`edmd.engine.state` (``par`` Particles,
``grid`` Grid, ``ev`` Events, ``cal`` Calendar, ``sc`` Scalars, ``model`` Model, ``lim``
Limits); the named scalars ``sc.fs[T_NOW]`` … are listed there.

Status codes returned by :func:`run_loop`.
"""

import numpy as np
from numba import njit

from .cells import build_cells
from .events import COLLAPSED, COLLIDED, OVERFLOW, RESORT, crossed_wall, dispatch, listed
from .geometry import advance, wrap_into_box, wrap_particle
from .gravity import to_lab
from .jit import kernel
from .layout import D, T, V, X
from .neighbours import build_all
from .predict import predict
from .prefetch import prefetch
from .queue import heap_build, heap_top, heap_update, likely_next, prefetch_refill, shift_keys
from .shear import offset_at, sheared
from .state import (
    BASE,
    COLLISIONS,
    ENERGY,
    EVENTS,
    IDLE,
    MASS,
    MOMENTUM,
    REBASES,
    RESCALES,
    SCALE,
    T_NOW,
    TRUE_NOW,
)

STOP_COLLISIONS = 0
STOP_TIME = 1
STOP_COLLAPSE = 2
STOP_NO_EVENTS = 3
STOP_BREAKDOWN = 4
STOP_IDLE = 5
STOP_OVERFLOW = 6
STOP_RESORT = 7


@njit(cache=True, error_model="numpy")
def predict_all(t, par, grid, nb, ev, cal):
    """Predict every particle's event at engine time t and rebuild the calendar."""
    key = np.empty(par.P.shape[0])
    for i in range(par.P.shape[0]):
        key[i] = predict(i, t, par, grid, nb, ev, -1)
    heap_build(cal, key)


@njit(cache=True)
def initialize(par, grid, nb, ev, cal):
    """Cells, lists and the first event of every particle, all clocks at engine time 0
    (positions must be inside the box). False if a neighbour list would overflow."""
    par.P[:, T] = 0.0
    build_cells(par.P, grid)
    if listed(nb) and not build_all(par, grid, nb):
        return False
    predict_all(0.0, par, grid, nb, ev, cal)
    return True


@kernel()
def wrap_records(par, box):
    """Wrap every (synchronised) position into the box, counting the images: the start of a
    neighbour-list restart."""
    for i in range(par.P.shape[0]):
        wrap_particle(i, par.P, par.images, box)


@kernel()
def rebase(t, par, grid, cal, sc, ev):
    """Move every particle to engine time t and make t the new time origin.

    Keeps clocks small so that positions keep full precision over long runs. Event times shift
    by the same amount (the calendar's origin with them), so their order survives and nothing
    is re-predicted.
    """
    shift_keys(cal, t)
    P = par.P
    dim = grid.box.shape[0]
    falling = grid.g_norm > 0.0
    for i in range(P.shape[0]):
        advance(i, t, P, dim)
        if falling:
            # the falling frame of the new origin is the lab at t
            to_lab(P, i, grid.gravity, t, dim)
        P[i, T] = 0.0
    kick_at = ev.kick_at
    for i in range(kick_at.shape[0]):
        kick_at[i] -= t
    cand = ev.cand
    for i in range(cand.shape[0]):
        cand[i, 0] -= t
    sc.fs[BASE] = sc.fs[TRUE_NOW]
    sc.fs[T_NOW] = 0.0
    sc.ist[REBASES] += 1


@kernel()
def read_state(par, grid, sc, pos, vel, img):
    """The state at the engine's time, in the user's particle order (row ``order[k]`` for engine
    particle k), without temporaries: ``pos`` wrapped into [0, L) with the crossings counted
    into ``img`` (by the same :func:`wrap_into_box` as :class:`edmd.state.State`), ``vel`` the
    true velocities (engine velocities / S). Under Lees–Edwards shear the image counts along x
    hold the box periods only, not the sliding offsets."""
    P, images, order, g = par.P, par.images, par.order, grid.gravity
    t = sc.fs[T_NOW]
    scale = sc.fs[SCALE]
    box = grid.box
    dim = box.shape[0]
    tt = 0.5 * t * t
    shear = sheared(grid)
    offset = offset_at(grid, t) if shear else 0.0
    for k in range(P.shape[0]):
        u = order[k]
        dt = t - P[k, T]
        for a in range(dim):
            # lab = falling frame + g t²/2, + g t (g = 0 without gravity)
            pos[u, a] = P[k, X + a] + P[k, V + a] * dt + g[a] * tt
            img[u, a] = images[k, a]
            vel[u, a] = (P[k, V + a] + g[a] * t) / scale
        if shear:
            # a particle up to the skin past the sliding boundary is still in the image row
            # it flies in: its primary is shifted back by δ and γ̇ L_y (edmd.engine.shear)
            row = np.floor(pos[u, 1] / box[1])
            pos[u, 0] -= row * offset
            vel[u, 0] -= row * grid.jump
    wrap_into_box(pos, img, box)


@kernel(inline="always")
def momentum(par, k):
    """Σ m v_k over all particles (engine units)."""
    P, mass = par.P, par.mass
    p = 0.0
    for i in range(P.shape[0]):
        p += mass[i] * P[i, V + k]
    return p


@kernel(inline="always")
def shift_velocities(par, k, u):
    """Subtract u from every particle's velocity component k."""
    P = par.P
    for i in range(P.shape[0]):
        P[i, V + k] -= u


@kernel(inline="always")
def energy_sum(par, dim, q):
    """Σ ½ m |v|² + Σ ½ q m (σ/2)² |ω|² over all particles, engine units: the sum that the
    collisions decrement by what they dissipate (``fs[ENERGY]``; the spins' energy is in it
    because collisions take their losses from both)."""
    P, mass, spin = par.P, par.mass, par.spin
    e2 = 0.0
    for i in range(P.shape[0]):
        for k in range(dim):
            e2 += mass[i] * P[i, V + k] * P[i, V + k]
    rot = 0.0
    for i in range(spin.shape[0]):
        w2 = 0.0
        for k in range(3):
            w2 += spin[i, k] * spin[i, k]
        rot += q * mass[i] * (0.5 * P[i, D]) ** 2 * w2
    return 0.5 * (e2 + rot)


@kernel()
def rescale(target_temperature, par, dim, sc, q):
    """Remove the centre-of-mass velocity and scale engine velocities to ``target_temperature``
    (and the spins of rough particles by the same factor; ``q`` their inertia factor).

    S is multiplied by the factor, so true velocities (engine / S) and true time are unchanged
    by the operation itself. All particles must be synchronised (call :func:`rebase` first) and
    all events re-predicted afterwards.
    """
    P, mass, fs = par.P, par.mass, sc.fs
    n = P.shape[0]
    for k in range(dim):
        shift_velocities(par, k, momentum(par, k) / fs[MASS])
    e2 = 0.0
    for i in range(n):
        for k in range(dim):
            e2 += mass[i] * P[i, V + k] * P[i, V + k]
    if e2 <= 0.0:
        return
    f = np.sqrt(target_temperature * dim * n / e2)
    for i in range(n):
        for k in range(dim):
            P[i, V + k] *= f
    # spins are in engine units too (S × true ones); no rows for smooth particles
    spin = par.spin
    for i in range(spin.shape[0]):
        for k in range(3):
            spin[i, k] *= f
    fs[SCALE] *= f
    fs[ENERGY] = energy_sum(par, dim, q)
    for k in range(3):
        fs[MOMENTUM + k] = 0.0  # the centre of mass is at rest now
    sc.ist[RESCALES] += 1


@kernel(inline="always")
def keep_momentum(par, grid, model, sc, dim):
    """Remove the round-off of the total momentum, where only collisions change velocities.

    Each collision conserves momentum only to round-off, so the total drifts by about 10⁻¹⁶
    of the thermal momentum per collision, and a gas that cools by many decades without
    rescaling (its centre of mass does not cool) ends up drifting as a whole: at ε = 0.8 its
    centre-of-mass speed reached the thermal speed after 600 collisions per particle, the
    particles then crossed cells instead of colliding and the run stopped as idle. The drift
    from the momentum the run keeps (``fs[MOMENTUM]``: the start's, zero after a rescaling) is
    removed once it exceeds 10⁻¹⁰ of the thermal momentum (never in a run that keeps its
    temperature, so those runs are untouched). Walls, gravity, driving and shear change the
    momentum on purpose: there nothing is done. Call with all particles synchronised."""
    if grid.g_norm > 0.0 or grid.walls.kind.shape[0] > 0 or grid.jump != 0.0:
        return
    if model.drive.params[0] != 0.0:
        return
    fs = sc.fs
    # the drift per axis (zero on the axes a 2D run lacks); no arrays in compiled loops
    u0 = (momentum(par, 0) - fs[MOMENTUM]) / fs[MASS]
    u1 = (momentum(par, 1) - fs[MOMENTUM + 1]) / fs[MASS]
    u2 = (momentum(par, 2) - fs[MOMENTUM + 2]) / fs[MASS] if dim == 3 else 0.0
    if u0 * u0 + u1 * u1 + u2 * u2 <= 1e-20 * 2.0 * max(fs[ENERGY], 0.0) / fs[MASS]:
        return
    shift_velocities(par, 0, u0)
    shift_velocities(par, 1, u1)
    if dim == 3:
        shift_velocities(par, 2, u2)


@kernel(error_model="numpy")
def run_loop(par, grid, nb, ev, cal, sc, model, lim):
    """Process events until ``ist[COLLISIONS] == lim.stop_collisions`` or true time would pass
    ``lim.stop_time``; returns a STOP_* code.

    Nothing is done at the stop itself, so a run cut into chunks is bit-identical to one run
    in a single call. Re-basing (every ``rebase_every`` collisions) and rescaling (every
    ``rescale_every``) happen at collision counts for the same reason.

    Collapse: a collision of a particle whose previous collision lies less than
    ``collapse_rel_dt`` × (smallest diameter / rms speed) back in time increments its burst
    counter (any other resets it); more than ``collapse_collisions`` in a row stops the run.
    More than ``idle_limit`` events (if > 0) without a collision stop it too: the particles then
    fly on for ever without meeting (e.g. a collapsed cluster moving rigidly).

    What an event is and which handler runs it is decided in one place,
    :func:`edmd.engine.events.dispatch`; the loop only pops events, stops, runs the
    whole-system operations at collision counts and re-predicts. Prediction, the calendar
    update and the handlers (collision rule, cell-list moves) are inlined here: a call passes
    every array as a struct of seven words, a dozen arrays per prediction,
    which measured 10–18 % of the loop once the reference counting was gone (``jit``). Their
    code then compiles under this function's error model, NumPy's (no ZeroDivisionError), which
    the branch-free pair test relies on. Every kind of event ends in the one re-prediction block
    at the bottom, so that each inlined kernel is compiled once (the first run compiles in
    ≈ 16 s; with four copies it took 40).
    """
    P, cellc, evp, evc = par.P, grid.cellc, ev.partner, ev.stamp
    fs, ist = sc.fs, sc.ist
    stop_collisions, stop_time = lim.stop_collisions, lim.stop_time
    rebase_every, rescale_every, idle_limit = lim.rebase_every, lim.rescale_every, lim.idle_limit
    dim = grid.box.shape[0]
    while True:
        if ist[COLLISIONS] >= stop_collisions:
            return STOP_COLLISIONS
        i, te = heap_top(cal)
        nx = likely_next(cal.queue)
        if nx >= 0:
            # start loading the probable next event's particle now, so that its cache misses
            # overlap with this event's work instead of following it
            prefetch(P, nx)
            prefetch(evp, nx)
            prefetch(evc, nx)
            prefetch(cellc, nx)
        base = fs[BASE]
        scale = fs[SCALE]
        if te != te:
            # NaN: velocities or times under- or overflowed (e.g. a gas cooled to 1e-300)
            return STOP_BREAKDOWN
        if te == np.inf or base + scale * te > stop_time:
            if stop_time == np.inf:
                return STOP_NO_EVENTS
            fs[T_NOW] = (stop_time - base) / scale
            fs[TRUE_NOW] = stop_time
            return STOP_TIME
        ist[EVENTS] += 1
        ist[IDLE] += 1
        if idle_limit > 0 and ist[IDLE] > idle_limit:
            return STOP_IDLE
        fs[T_NOW] = te
        # after the stops, so that a run cut into chunks moves the cursor as one run does; two
        # steps, so that it keeps ahead of a bucket with more members than events
        prefetch_refill(2, cal)
        advance(i, te, P, dim)
        # the cell wall i crosses (-1: another kind of event), for its re-prediction
        crossed = crossed_wall(evp[i])
        # the particles to re-predict: i, then `second` if >= 0
        second, report = dispatch(i, te, par, grid, nb, ev, sc, model, lim)
        if report == OVERFLOW:
            # nothing changed; the driver grows the lists and restarts them
            return STOP_OVERFLOW
        if report == COLLIDED:
            # whole-system operations at collision counts, so that chunked runs agree
            nc = ist[COLLISIONS]
            if rescale_every > 0 and nc % rescale_every == 0:
                rebase(te, par, grid, cal, sc, ev)
                rescale(lim.rescale_temperature, par, dim, sc, model.roughness[2])
                predict_all(0.0, par, grid, nb, ev, cal)
                continue
            if rebase_every > 0 and nc % rebase_every == 0:
                rebase(te, par, grid, cal, sc, ev)
                # the running sum of the energy keeps the absolute round-off of its start, so
                # a gas left to cool by many decades without rescaling would read it as zero
                # (and every collision as a burst of inelastic collapse): re-add it here, at
                # collision counts (not in rebase, which the driver also calls between chunks,
                # so that chunked runs agree)
                sc.fs[ENERGY] = energy_sum(par, dim, model.roughness[2])
                keep_momentum(par, grid, model, sc, dim)
                te = 0.0
            if lim.resort_every > 0 and nc % lim.resort_every == 0:
                # the driver re-sorts the storage (engine.storage) after the re-prediction
                report = RESORT
        # One place that re-predicts, so that the inlined prediction and calendar update are
        # compiled once (four copies doubled the first run's compile time).
        a = i
        while True:
            t_next = predict(a, te, par, grid, nb, ev, crossed)
            heap_update(a, t_next, cal)
            if second < 0:
                break
            a = second
            second = -1
            crossed = -1
        if report == COLLAPSED:
            return STOP_COLLAPSE
        if report == RESORT:
            return STOP_RESORT
