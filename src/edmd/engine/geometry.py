"""Geometry of the periodic box: the stable collision time of two moving spheres, and the
wrapping of positions into the box.

Convention: dr = r_i − r_j, dv = v_i − v_j at a common time; contact at |dr| = σ_ij. 2D pairs
pass zero z components.
"""

import numpy as np

from .jit import kernel
from .layout import T, V, X

INF = np.inf


@kernel(inline="always", error_model="numpy")
def collision_time(dx, dy, dz, dvx, dvy, dvz, sigma):
    """Time from now until |dr + dv t| = sigma, or inf.

    Robust form (Bannerman, Strobl, Formella & Pöschel, Comp. Part. Mech. 1, 191 (2014)):
    receding pairs (dr·dv >= 0) never collide, even when overlapping by round-off; approaching
    pairs at or inside contact collide at once (0); otherwise the smaller root is taken in the
    cancellation-free form c / (−b + √(b² − a c)). This is what makes grazing and touching
    pairs simply work instead of repeating the same collision.

    Written without data-dependent branches (the root is computed for every pair and selected
    away when the pair does not meet): whether a pair approaches is a coin flip the processor
    would mispredict, and this is the innermost test of every prediction. The division by zero
    of a pair that does not meet is selected away, so callers compile with NumPy's error model
    (no ZeroDivisionError), as this function does.
    """
    b = dx * dvx + dy * dvy + dz * dvz
    c = dx * dx + dy * dy + dz * dz - sigma * sigma
    disc = b * b - (dvx * dvx + dvy * dvy + dvz * dvz) * c
    t = c / (-b + np.sqrt(max(disc, 0.0)))
    t = max(t, 0.0)
    meet = (b < 0.0) & (disc >= 0.0)
    return t if meet else INF


@kernel(inline="always")
def advance(i, t, P, dim):
    """Move particle i along its straight line to engine time t (its clock becomes t)."""
    dt = t - P[i, T]
    for k in range(dim):
        P[i, X + k] += P[i, V + k] * dt
    P[i, T] = t


@kernel()
def wrap_into_box(pos, img, box):
    """Wrap positions ``pos`` (N, d) into [0, L) per axis in place, adding the boxes crossed
    to the image counts ``img`` (N, d). The one rule for every wrap: :class:`edmd.state.State`
    and the engine's read-out both call it."""
    for i in range(pos.shape[0]):
        for a in range(pos.shape[1]):
            s = np.floor(pos[i, a] / box[a])
            img[i, a] += np.int64(s)
            x = pos[i, a] - box[a] * s
            # x - L*floor(x/L) can round to exactly L for tiny negative x
            if x >= box[a]:
                x -= box[a]
            if x < 0.0:
                x = 0.0
            pos[i, a] = x


@kernel(inline="always")
def wrap_particle(i, P, images, box):
    """Wrap particle i's record position into [0, L) when it is less than one box outside
    (after a free flight), counting the image crossed."""
    for k in range(box.shape[0]):
        x = P[i, X + k]
        if x < 0.0:
            P[i, X + k] = x + box[k]
            images[i, k] -= 1
        elif x >= box[k]:
            P[i, X + k] = x - box[k]
            images[i, k] += 1
