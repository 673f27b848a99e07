"""Prediction: the next event of one particle, a collision or a cell crossing.

Partner code in ``evp``: j >= 0 a collision with particle j (valid while ``ncoll[j] == evc[i]``),
−1 − w a crossing of cell wall w (see :func:`cells.crossing_time`), NO_EVENT for none.
"""

import numpy as np
from numba import njit

from .cells import crossing_time
from .geometry import collision_time
from .layout import D, T, V, X

NO_EVENT = -1_000_000
INF = np.inf


@njit(cache=True, inline="always")
def _periodic(c, n, length):
    """Cell coordinate c wrapped into [0, n) and the image shift that goes with it."""
    if c < 0:
        return c + n, -length
    if c >= n:
        return c - n, length
    return c, 0.0


@njit(cache=True)
def predict(i, t, P, ncoll, cellc, head, nxt, box, ncell, cellw, evp, evc):
    """The time of the earliest event of particle i after time t; its partner code and the
    partner's collision counter go to ``evp[i]``, ``evc[i]`` (the time itself lives only in
    the event queue).

    Particle i must be synchronised to t (``P[i, T] == t``); every other particle j is taken at
    its own clock and moved along its straight line to t. A neighbour cell across the periodic
    boundary is seen through the image shift of the *cell offset*, not the minimum image, so
    that the pair is treated in the image in which it can meet while both stay in their cells.
    Candidates later than the best event so far are rejected early (inside collision_time).
    """
    dim = cellw.shape[0]
    best, wall = crossing_time(P, cellc, i, cellw)
    partner = NO_EVENT if wall < 0 else -1 - wall
    xi = P[i, X]
    yi = P[i, X + 1]
    vxi = P[i, V]
    vyi = P[i, V + 1]
    zi = 0.0
    vzi = 0.0
    nz = 1
    if dim == 3:
        zi = P[i, X + 2]
        vzi = P[i, V + 2]
        nz = 3
    di = P[i, D]
    for oz in range(nz):
        sz = 0.0
        cz = 0
        if dim == 3:
            cz, sz = _periodic(cellc[i, 2] + oz - 1, ncell[2], box[2])
        for oy in range(3):
            cy, sy = _periodic(cellc[i, 1] + oy - 1, ncell[1], box[1])
            for ox in range(3):
                cx, sx = _periodic(cellc[i, 0] + ox - 1, ncell[0], box[0])
                c = cx + ncell[0] * (cy + ncell[1] * cz)
                j = head[c]
                while j >= 0:
                    if j != i:
                        dtj = t - P[j, T]
                        vxj = P[j, V]
                        vyj = P[j, V + 1]
                        dx = xi - (P[j, X] + vxj * dtj + sx)
                        dy = yi - (P[j, X + 1] + vyj * dtj + sy)
                        dz = 0.0
                        dvz = 0.0
                        if dim == 3:
                            vzj = P[j, V + 2]
                            dz = zi - (P[j, X + 2] + vzj * dtj + sz)
                            dvz = vzi - vzj
                        tc = collision_time(dx, dy, dz, vxi - vxj, vyi - vyj, dvz,
                                            0.5 * (di + P[j, D]))
                        if tc < best:
                            best = tc
                            partner = j
                    j = nxt[j]
    evp[i] = partner
    if partner >= 0:
        evc[i] = ncoll[partner]
    else:
        evc[i] = -1
    return t + best
