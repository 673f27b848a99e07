"""What an event is, and the one dispatch that runs its handler.

Every particle has one predicted event, stored as a *code* in ``Events.partner`` (the time lives
in the calendar). The code says what kind of event it is:

=====================  ==========================================================
code                   event
=====================  ==========================================================
j >= 0                 collision with particle j (stale unless ``ncoll[j]`` still equals
                       ``Events.stamp[i]``)
−1 − w, 0 <= w < 2d    crossing of wall w of the particle's cell (w = 2k + 1 the upper
                       wall of axis k, 2k the lower one; :func:`cells.crossing_time`)
REBUILD_CODE           rebuild of the particle's neighbour list (neighbour scheme)
KICK_CODE              a random kick of the particle and a random partner
                       (:mod:`edmd.engine.drive`)
WALL_CODE − w          hit of wall w of the box (w = 2k lower, 2k + 1 upper wall of axis k;
                       :mod:`edmd.engine.walls`)
RECHECK_CODE           nothing happens: the particle is only predicted again (a sinusoidal
                       wall's search that ran out of steps before finding the hit, having
                       proved there is none until then; :func:`walls.sine_wall_time`)
NO_EVENT               none (its time is infinite, so it is never popped)
=====================  ==========================================================

Adding a kind of event (a neighbour-list rebuild, a wall of the box, a thermostat kick) takes a
code range and a constant here, a branch in :func:`kind_of`, a handler, one branch in
:func:`dispatch`, and its time in the prediction; the loop itself does not change.

Handlers work on the named groups of :mod:`edmd.engine.state` and return what the loop needs
to know: which second particle (if any) must be re-predicted besides ``i``, and whether a
collision happened (the loop counts collisions for its stops, re-basing and rescaling).
"""

import numpy as np

from .cells import cell_insert, cell_remove, linear_index
from .collide import collide
from .drive import on_kick
from .geometry import advance
from .jit import kernel
from .layout import V, X
from .neighbours import rebuild
from .shear import cross_sheared, image_velocity, offset_at, shear_transfer
from .state import (
    BAD_I,
    BAD_J,
    BASE,
    COLLISIONS,
    CROSSINGS,
    DISSIPATED,
    DMIN,
    ENERGY,
    IDLE,
    MASS,
    REBUILDS,
    SCALE,
    STALE,
    TRUE_NOW,
    VIRIAL,
)
from .transport import after_collision, before_collision, tracked
from .walls import on_wall

NO_EVENT = -1_000_000
#: the particle has moved δ from its list's centre (neighbour scheme)
REBUILD_CODE = -100
#: wall w of the box is WALL_CODE − w
WALL_CODE = -200
#: the particle's kick clock rings
KICK_CODE = -300
#: predict the particle again (no change to any state)
RECHECK_CODE = -400

# kinds, as :func:`kind_of` tells them apart
COLLISION = 0
CROSSING = 1
NONE = 2
REBUILD = 3
WALL = 4
KICK = 5
RECHECK = 6

# what a handler reports to the loop
NOTHING = 0  # no collision (a stale event, a crossing, a rebuild, a wall hit or a kick)
COLLIDED = 1  # a collision of i and the returned partner
COLLAPSED = 2  # a collision that completed an inelastic-collapse burst: stop the run
OVERFLOW = 3  # a neighbour list would overflow: nothing changed; grow the lists and restart
RESORT = 4  # (set by the loop) a collision after which the storage order is renewed


@kernel(inline="always")
def listed(nb):
    """True in the neighbour scheme (the lists have a capacity), False in the cell scheme.

    A run-time test, predicted right at every event: choosing the scheme by the group's type
    at compile time (overloads) made Numba 0.68 mis-inline the calendar's nested kernels."""
    return nb.nbr.shape[1] > 0


@kernel(inline="always")
def crossing_code(wall):
    """The event code of a crossing of cell wall ``wall`` (NO_EVENT if ``wall`` < 0: never)."""
    return NO_EVENT if wall < 0 else -1 - wall


@kernel(inline="always")
def wall_code(wall):
    """The event code of a hit of box wall ``wall`` (NO_EVENT if ``wall`` < 0: never)."""
    return NO_EVENT if wall < 0 else WALL_CODE - wall


@kernel(inline="always")
def kind_of(code):
    """The kind of event a partner code stands for (the common kinds tested first)."""
    if code >= 0:
        return COLLISION
    if code > REBUILD_CODE:
        return CROSSING
    if code == REBUILD_CODE:
        return REBUILD
    if code == KICK_CODE:
        return KICK
    if code == RECHECK_CODE:
        return RECHECK
    if code > NO_EVENT:
        return WALL
    return NONE


@kernel(inline="always")
def crossed_wall(code):
    """The cell wall w whose crossing the event code stands for, −1 if it is another kind."""
    return -1 - code if kind_of(code) == CROSSING else -1


@kernel(inline="always")
def on_collision(i, p, te, par, grid, ev, sc, model, lim):
    """The event "i collides with p" at engine time te: applied unless stale (p collided since
    the prediction) or, by round-off, the pair is no longer approaching. Returns (second,
    report): p, unless the event was stale (p was not touched), and NOTHING, COLLIDED or
    COLLAPSED."""
    P, ncoll, tlast, burst = par.P, par.ncoll, par.tlast, par.burst
    fs, ist = sc.fs, sc.ist
    if ev.stamp[i] != ncoll[p]:
        ist[STALE] += 1
        return -1, NOTHING
    advance(p, te, P, grid.box.shape[0])
    base = fs[BASE]
    scale = fs[SCALE]
    now_true = base + scale * te
    inv_scale = 1.0 / scale
    since_i = now_true - tlast[i]
    since_p = now_true - tlast[p]
    track = tracked(sc.flux)
    if track:
        before_collision(i, p, P, now_true, sc.flux)
    shift = 0.0
    image_speed = 0.0
    vx_before = 0.0
    vy_before = 0.0
    shear = grid.jump != 0.0  # (edmd.engine.shear.sheared)
    if shear:
        shift = offset_at(grid, te)
        image_speed = image_velocity(grid)
        vx_before = P[i, V]
        vy_before = P[i, V + 1]
    done, virial, lost = collide(
        i, p, par, grid.box, model, inv_scale, since_i, since_p, shift, image_speed
    )
    if not done:
        ist[STALE] += 1
        return p, NOTHING
    if track:
        after_collision(i, p, P, par.mass, grid.box, sc.flux)
    if shear:
        shear_transfer(i, p, par, grid, sc, shift, vx_before, vy_before, inv_scale)
    ist[COLLISIONS] += 1
    ist[IDLE] = 0
    ncoll[i] += 1
    ncoll[p] += 1
    fs[TRUE_NOW] = now_true
    fs[VIRIAL] += virial
    fs[DISSIPATED] += lost
    fs[ENERGY] -= lost * scale * scale
    tlast[i] = now_true
    tlast[p] = now_true
    if lim.collapse_collisions > 0:
        # time scale in true units: smallest diameter over the rms speed (under gravity,
        # where the energy sum holds potential energy too, the speed of a fall by dmin)
        if grid.g_norm > 0.0:
            vrms = np.sqrt(grid.g_norm * fs[DMIN])
        else:
            vrms = np.sqrt(2.0 * max(fs[ENERGY], 0.0) / fs[MASS]) * inv_scale
        tiny = lim.collapse_rel_dt * fs[DMIN] / max(vrms, 1e-300)
        if since_i < tiny:
            burst[i] += 1
        else:
            burst[i] = 0
        if since_p < tiny:
            burst[p] += 1
        else:
            burst[p] = 0
        if burst[i] > lim.collapse_collisions or burst[p] > lim.collapse_collisions:
            ist[BAD_I] = i
            ist[BAD_J] = p
            return p, COLLAPSED
    return p, COLLIDED


@kernel(inline="always")
def on_crossing(i, code, par, grid, sc):
    """The event "i crosses wall −1 − code of its cell": it moves to the list of the next cell
    (through the periodic boundary, wrapping its position and counting the image; through a
    Lees–Edwards boundary also shifted along x, :func:`~edmd.engine.shear.cross_sheared`)."""
    P, images = par.P, par.images
    cellc, ncell, box = grid.cellc, grid.ncell, grid.box
    w = -1 - code
    k = w // 2
    cell_remove(i, linear_index(cellc, i, ncell), grid.head, grid.nxt, grid.prv)
    # up (odd w) or down by one cell; the direction is arithmetic, not a branch, as the
    # processor could not predict it
    step = 2 * (w % 2) - 1
    c = cellc[i, k] + step
    if c == ncell[k]:
        c = 0
        P[i, X + k] -= box[k]
        images[i, k] += 1
        if k == 1 and grid.jump != 0.0:
            cross_sheared(i, True, par, grid, sc)
    elif c < 0:
        c = ncell[k] - 1
        P[i, X + k] += box[k]
        images[i, k] -= 1
        if k == 1 and grid.jump != 0.0:
            cross_sheared(i, False, par, grid, sc)
    cellc[i, k] = c
    cell_insert(i, linear_index(cellc, i, ncell), grid.head, grid.nxt, grid.prv)
    sc.ist[CROSSINGS] += 1


@kernel()
def on_rare(i, code, kind, te, par, grid, nb, ev, sc, model):
    """The handlers of the kinds that are rare in a periodic box of the cell scheme (a list
    rebuild, a wall hit, a re-check, a kick: ``kind`` of ``code``), compiled apart from the
    loop, whose inlined code stays that of a periodic box (the measurements:
    benchmarks/RESULTS.md)."""
    if kind == REBUILD:
        sc.ist[REBUILDS] += 1
        return -1, (NOTHING if rebuild(i, par, grid, nb) else OVERFLOW)
    if kind == WALL:
        if not on_wall(WALL_CODE - code, i, te, par, grid, sc, model.drive.rng):
            sc.ist[STALE] += 1
        return -1, NOTHING
    if kind == RECHECK:
        return -1, NOTHING  # the loop re-predicts i; nothing else changes
    return on_kick(i, te, par, ev, sc, model.drive, grid), NOTHING


@kernel(inline="always")
def dispatch(i, te, par, grid, nb, ev, sc, model, lim):
    """Run the handler of particle i's event at engine time te (i is already moved to te).
    Returns (second, report): the other particle to re-predict (−1 if none) and the handler's
    report. The one place that decides what an event is."""
    code = ev.partner[i]
    kind = kind_of(code)
    if kind == COLLISION:
        return on_collision(i, code, te, par, grid, ev, sc, model, lim)
    if kind == CROSSING:
        on_crossing(i, code, par, grid, sc)
        return -1, NOTHING
    # ("no event" only ever has an infinite time, which stops the loop before)
    return on_rare(i, code, kind, te, par, grid, nb, ev, sc, model)
