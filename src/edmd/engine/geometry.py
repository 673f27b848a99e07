"""Pair geometry: the stable collision time of two moving spheres.

Convention: dr = r_i − r_j, dv = v_i − v_j at a common time; contact at |dr| = σ_ij.
"""

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True)
def collision_time(dr, dv, sigma):
    """Time from now until |dr + dv t| = sigma, or inf.

    Robust form (Bannerman, Strobl, Formella & Pöschel, Comp. Part. Mech. 1, 191 (2014)):
    receding pairs (dr·dv >= 0) never collide, even when overlapping by round-off; approaching
    pairs at or inside contact collide at once (0); otherwise the smaller root is taken in the
    cancellation-free form c / (−b + √(b² − a c)). This is what makes grazing and touching
    pairs simply work instead of repeating the same collision.
    """
    b = 0.0
    dv2 = 0.0
    dr2 = 0.0
    for k in range(dr.shape[0]):
        b += dr[k] * dv[k]
        dv2 += dv[k] * dv[k]
        dr2 += dr[k] * dr[k]
    if b >= 0.0:
        return INF
    c = dr2 - sigma * sigma
    if c <= 0.0:
        return 0.0
    disc = b * b - dv2 * c
    if disc < 0.0:
        return INF
    return c / (-b + np.sqrt(disc))
