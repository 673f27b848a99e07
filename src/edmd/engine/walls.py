"""Hard walls of the box: when a particle meets one, and what the hit does
(:mod:`edmd.boundary` is the Python side: the models, their parameters and their checks).

Wall w = 2k is the lower wall of axis k (the plane x_k = 0), w = 2k + 1 the upper one
(x_k = L_k); a particle of diameter σ meets a wall when its centre is σ/2 from it. The group
``Walls`` (:mod:`edmd.engine.state`) holds per wall its kind and two parameters, and what the
walls did: the normal momentum they took up (for the pressure on each wall), the energy they
put in (negative: took out) and their hits; in a fully periodic box its arrays have no rows
(:func:`walled` is False) and nothing here runs.

Thermal walls (and random kicks, :mod:`edmd.engine.drive`) draw random numbers from one
SplitMix64 stream (G. Steele, D. Lea & C. Flood, OOPSLA 2014; the constants are those of the
paper) whose 64-bit state (``Drive.rng``) is part of the engine state and so of every
checkpoint: a resumed run draws the same numbers as an uninterrupted one.
"""

import numpy as np

from .jit import kernel
from .layout import D, V, X
from .state import ENERGY, SCALE

# Same codes as edmd.boundary (kept literal, like the restitution codes; a test checks them).
KIND_PERIODIC = 0
KIND_WALL = 1
KIND_THERMAL = 2
KIND_SAWTOOTH = 3

INF = np.inf

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
#: 2^-53: a 53-bit integer times this is a double in [0, 1)
_UNIT = 1.0 / 9007199254740992.0


@kernel(inline="always")
def walled(walls):
    """True if the box has walls (the group's arrays have rows)."""
    return walls.kind.shape[0] > 0


@kernel(inline="always")
def uniform(rng):
    """The next double in [0, 1) of the SplitMix64 stream whose state is ``rng[0]``."""
    z = rng[0] + _GOLDEN
    rng[0] = z
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return np.float64(z >> _S11) * _UNIT


@kernel(inline="always")
def gaussian(rng):
    """A standard normal variate (Box–Muller, one of the pair)."""
    u1 = uniform(rng)
    u2 = uniform(rng)
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2)


@kernel(inline="always", error_model="numpy")
def wall_time(P, i, box, walls):
    """Time from particle i's clock until it meets a wall, and the wall (−1: never). A particle
    found (by round-off) already past its contact plane meets the wall at once."""
    best = INF
    wall = -1
    r = 0.5 * P[i, D]
    for k in range(box.shape[0]):
        if walls.kind[2 * k] == KIND_PERIODIC:
            continue
        v = P[i, V + k]
        if v > 0.0:
            t = (box[k] - r - P[i, X + k]) / v
            w = 2 * k + 1
        elif v < 0.0:
            t = (r - P[i, X + k]) / v
            w = 2 * k
        else:
            continue
        t = max(t, 0.0)
        if t < best:
            best = t
            wall = w
    return best, wall


@kernel(inline="always")
def reflect(kind, params, vn, m, scale, rng):
    """The inward normal velocity (engine units) after a hit at inward normal velocity vn < 0;
    mirrors :meth:`edmd.boundary.WallModel.reflect` (a thermal wall draws it)."""
    if kind == KIND_WALL:
        return -params[0] * vn
    if kind == KIND_SAWTOOTH:
        return -params[0] * vn + (1.0 + params[0]) * params[1] * scale
    # thermal: Rayleigh of scale √(T_w/m) (true units)
    return np.sqrt(-2.0 * params[0] / m * np.log1p(-uniform(rng))) * scale


@kernel(inline="always")
def on_wall(w, i, te, par, grid, sc, rng):
    """Particle i (synchronised to the event at engine time te) hits wall w: its velocity
    changes by the wall's rule, the wall's momentum, energy and hit sums grow, and its collision
    count (the stamp of the other particles' events with it) too. False (nothing changed) if,
    by round-off, it is not moving into the wall. Under gravity the rule acts on the lab
    velocity u + g te (:mod:`edmd.engine.gravity`)."""
    P, mass = par.P, par.mass
    box, walls, g = grid.box, grid.walls, grid.gravity
    k = w // 2
    inward = 1.0 - 2.0 * (w % 2)
    vn = (P[i, V + k] + g[k] * te) * inward
    if vn >= 0.0:
        return False
    fs = sc.fs
    scale = fs[SCALE]
    m = mass[i]
    kind = walls.kind[w]
    before = 0.0
    for a in range(box.shape[0]):
        va = P[i, V + a] + g[a] * te
        before += va * va
    out = reflect(kind, walls.params[w], vn, m, scale, rng)
    P[i, V + k] = out * inward - g[k] * te
    if kind == KIND_THERMAL:
        spread = np.sqrt(walls.params[w, 0] / m) * scale
        for a in range(box.shape[0]):
            if a != k:
                P[i, V + a] = spread * gaussian(rng) - g[a] * te
    after = 0.0
    for a in range(box.shape[0]):
        va = P[i, V + a] + g[a] * te
        after += va * va
    gained = 0.5 * m * (after - before)
    fs[ENERGY] += gained
    inv = 1.0 / scale
    walls.work[w] += gained * inv * inv
    walls.impulse[w] += m * (out - vn) * inv
    walls.hits[w] += 1
    par.ncoll[i] += 1
    return True
