"""The event loop and the whole-system operations around it (initialise, re-base, rescale).

Engine time ``t`` runs from the last re-basing; true time = ``base + S t`` where S is the
cumulative velocity rescaling factor (engine velocities are S × true velocities). Scalars live
in two small arrays so that the loop can be stopped and resumed exactly:

``fs`` float64: [T_NOW] engine time, [BASE] true time at engine time 0, [SCALE] S,
[TRUE_NOW] true time, [VIRIAL] Σ σ_ij |Δp| (true units), [DISSIPATED] energy lost (true units),
[ENERGY] kinetic energy in engine units, [MASS] total mass, [DMIN] smallest diameter.

``ist`` int64: [COLLISIONS], [EVENTS], [CROSSINGS], [STALE], [BAD_I], [BAD_J], [RESCALES],
[REBASES], [IDLE] events since the last collision.

Status codes returned by :func:`run_loop`.
"""

import numpy as np
from numba import njit

from .cells import build_cells, cell_insert, cell_remove, linear_index
from .collide import collide
from .layout import T, V, X
from .predict import predict
from .queue import heap_build, heap_update

T_NOW, BASE, SCALE, TRUE_NOW, VIRIAL, DISSIPATED, ENERGY, MASS, DMIN = range(9)
N_FS = 9
COLLISIONS, EVENTS, CROSSINGS, STALE, BAD_I, BAD_J, RESCALES, REBASES, IDLE = range(9)
N_IST = 9

STOP_COLLISIONS = 0
STOP_TIME = 1
STOP_COLLAPSE = 2
STOP_NO_EVENTS = 3
STOP_BREAKDOWN = 4
STOP_IDLE = 5


@njit(cache=True)
def predict_all(t, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc, heap, hpos, hkey):
    """Predict every particle's event at engine time t and rebuild the queue."""
    key = np.empty(P.shape[0])
    for i in range(P.shape[0]):
        key[i] = predict(i, t, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc)
    heap_build(heap, hpos, hkey, key)


@njit(cache=True)
def initialize(P, ncoll, cellc, head, nxt, prv, box, ncell, cellw, evp, evc, heap, hpos, hkey):
    """Cells and the first event of every particle, all clocks at engine time 0."""
    P[:, T] = 0.0
    build_cells(P, cellc, head, nxt, prv, cellw, ncell)
    predict_all(0.0, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc, heap, hpos, hkey)


@njit(cache=True, inline="always")
def _advance(i, t, P, dim):
    """Move particle i along its straight line to engine time t (its clock becomes t)."""
    dt = t - P[i, T]
    for k in range(dim):
        P[i, X + k] += P[i, V + k] * dt
    P[i, T] = t


@njit(cache=True)
def rebase(t, P, dim, hkey, fs, ist):
    """Move every particle to engine time t and make t the new time origin.

    Keeps clocks small so that positions keep full precision over long runs. Event times shift
    by the same amount, so the heap order (non-strict) survives and nothing is re-predicted.
    """
    for p in range(hkey.shape[0]):
        hkey[p] -= t
    for i in range(P.shape[0]):
        _advance(i, t, P, dim)
        P[i, T] = 0.0
    fs[BASE] = fs[TRUE_NOW]
    fs[T_NOW] = 0.0
    ist[REBASES] += 1


@njit(cache=True)
def rescale(target_temperature, mass, P, dim, fs, ist):
    """Remove the centre-of-mass velocity and scale engine velocities to ``target_temperature``.

    S is multiplied by the factor, so true velocities (engine / S) and true time are unchanged
    by the operation itself. All particles must be synchronised (call :func:`rebase` first) and
    all events re-predicted afterwards.
    """
    n = P.shape[0]
    mtot = fs[MASS]
    for k in range(dim):
        p = 0.0
        for i in range(n):
            p += mass[i] * P[i, V + k]
        vcm = p / mtot
        for i in range(n):
            P[i, V + k] -= vcm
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
    fs[SCALE] *= f
    fs[ENERGY] = 0.5 * e2 * f * f
    ist[RESCALES] += 1


@njit(cache=True)
def run_loop(P, ncoll, tlast, burst, images, cellc, head, nxt, prv,
             box, ncell, cellw, mass, kind, params,
             evp, evc, heap, hpos, hkey, fs, ist,
             stop_collisions, stop_time, rebase_every, rescale_every, rescale_temperature,
             collapse_collisions, collapse_rel_dt, idle_limit):
    """Process events until ``ist[COLLISIONS] == stop_collisions`` or true time would pass
    ``stop_time``; returns a STOP_* code.

    Nothing is done at the stop itself, so a run cut into chunks is bit-identical to one run
    in a single call. Re-basing (every ``rebase_every`` collisions) and rescaling (every
    ``rescale_every``) happen at collision counts for the same reason.

    Collapse: a collision of a particle whose previous collision lies less than
    ``collapse_rel_dt`` × (smallest diameter / rms speed) back in time increments its burst
    counter (any other resets it); more than ``collapse_collisions`` in a row stops the run.
    More than ``idle_limit`` events (if > 0) without a collision stop it too: the particles then
    fly on for ever without meeting (e.g. a collapsed cluster moving rigidly).
    """
    dim = box.shape[0]
    out = np.zeros(2)
    while True:
        if ist[COLLISIONS] >= stop_collisions:
            return STOP_COLLISIONS
        i = heap[0]
        te = hkey[0]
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
        p = evp[i]
        if p >= 0:
            if evc[i] != ncoll[p]:
                # the partner collided since this was predicted
                ist[STALE] += 1
                _advance(i, te, P, dim)
                t_next = predict(i, te, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc)
                heap_update(i, t_next, heap, hpos, hkey)
                continue
            _advance(i, te, P, dim)
            _advance(p, te, P, dim)
            now_true = base + scale * te
            inv_scale = 1.0 / scale
            since_i = now_true - tlast[i]
            since_p = now_true - tlast[p]
            collapsed = False
            if collide(i, p, P, box, mass, kind, params, inv_scale, since_i, since_p, out):
                ist[COLLISIONS] += 1
                ist[IDLE] = 0
                ncoll[i] += 1
                ncoll[p] += 1
                fs[TRUE_NOW] = now_true
                fs[VIRIAL] += out[0]
                fs[DISSIPATED] += out[1]
                fs[ENERGY] -= out[1] * scale * scale
                tlast[i] = now_true
                tlast[p] = now_true
                if collapse_collisions > 0:
                    # time scale in true units: smallest diameter over the rms speed
                    vrms = np.sqrt(2.0 * max(fs[ENERGY], 0.0) / fs[MASS]) * inv_scale
                    tiny = collapse_rel_dt * fs[DMIN] / max(vrms, 1e-300)
                    if since_i < tiny:
                        burst[i] += 1
                    else:
                        burst[i] = 0
                    if since_p < tiny:
                        burst[p] += 1
                    else:
                        burst[p] = 0
                    collapsed = burst[i] > collapse_collisions or burst[p] > collapse_collisions
                    if collapsed:
                        # stop after the two partners are re-predicted, below
                        ist[BAD_I] = i
                        ist[BAD_J] = p
                nc = ist[COLLISIONS]
                if not collapsed and rescale_every > 0 and nc % rescale_every == 0:
                    rebase(te, P, dim, hkey, fs, ist)
                    rescale(rescale_temperature, mass, P, dim, fs, ist)
                    predict_all(0.0, P, ncoll, cellc, head, nxt, box, ncell, cellw,
                                evp, evc, heap, hpos, hkey)
                    continue
                if not collapsed and rebase_every > 0 and nc % rebase_every == 0:
                    rebase(te, P, dim, hkey, fs, ist)
                    te = 0.0
            else:
                ist[STALE] += 1
            t_next = predict(i, te, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc)
            heap_update(i, t_next, heap, hpos, hkey)
            t_next = predict(p, te, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc)
            heap_update(p, t_next, heap, hpos, hkey)
            if collapsed:
                return STOP_COLLAPSE
        else:
            # a cell crossing (p = −1 − wall); "no event" (NO_EVENT) only ever has an infinite
            # time, which stopped the loop above
            w = -1 - p
            k = w // 2
            _advance(i, te, P, dim)
            cell_remove(i, linear_index(cellc, i, ncell), head, nxt, prv)
            if w % 2 == 1:
                c = cellc[i, k] + 1
                if c == ncell[k]:
                    c = 0
                    P[i, X + k] -= box[k]
                    images[i, k] += 1
            else:
                c = cellc[i, k] - 1
                if c < 0:
                    c = ncell[k] - 1
                    P[i, X + k] += box[k]
                    images[i, k] -= 1
            cellc[i, k] = c
            cell_insert(i, linear_index(cellc, i, ncell), head, nxt, prv)
            ist[CROSSINGS] += 1
            t_next = predict(i, te, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc)
            heap_update(i, t_next, heap, hpos, hkey)
