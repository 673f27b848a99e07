"""Pair geometry: the stable collision time of two moving spheres.

Convention: dr = r_i − r_j, dv = v_i − v_j at a common time; contact at |dr| = σ_ij. 2D pairs
pass zero z components.
"""

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True, inline="always")
def collision_time(dx, dy, dz, dvx, dvy, dvz, sigma):
    """Time from now until |dr + dv t| = sigma, or inf.

    Robust form (Bannerman, Strobl, Formella & Pöschel, Comp. Part. Mech. 1, 191 (2014)):
    receding pairs (dr·dv >= 0) never collide, even when overlapping by round-off; approaching
    pairs at or inside contact collide at once (0); otherwise the smaller root is taken in the
    cancellation-free form c / (−b + √(b² − a c)). This is what makes grazing and touching
    pairs simply work instead of repeating the same collision.
    """
    b = dx * dvx + dy * dvy + dz * dvz
    if b >= 0.0:
        return INF
    c = dx * dx + dy * dy + dz * dz - sigma * sigma
    if c <= 0.0:
        return 0.0
    disc = b * b - (dvx * dvx + dvy * dvy + dvz * dvz) * c
    if disc < 0.0:
        return INF
    return c / (-b + np.sqrt(disc))
