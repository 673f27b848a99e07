"""Prediction: the next event of one particle, a collision or a cell crossing.

Partner code in ``evp``: j >= 0 a collision with particle j (valid while ``ncoll[j] == evc[i]``),
−1 − w a crossing of cell wall w (see :func:`cells.crossing_time`), NO_EVENT for none.
"""

import numpy as np
from numba import njit

from .cells import crossing_time
from .geometry import collision_time

NO_EVENT = -1_000_000
INF = np.inf


@njit(cache=True)
def predict(i, t, r, v, tl, ncoll, cellc, head, nxt, box, ncell, cellw, diam,
            evt, evp, evc, dr, dv):
    """Store in (evt, evp, evc)[i] the earliest event of particle i after time t.

    Particle i must be synchronised to t (``tl[i] == t``); every other particle j is taken at
    its own clock and moved along its straight line to t. A neighbour cell across the periodic
    boundary is seen through the image shift of the *cell offset*, not the minimum image, so
    that the pair is treated in the image in which it can meet while both stay in their cells.
    """
    dim = r.shape[1]
    best, wall = crossing_time(r, v, cellc, i, cellw)
    partner = NO_EVENT if wall < 0 else -1 - wall
    noff = 1
    for k in range(dim):
        noff *= 3
    for m in range(noff):
        mm = m
        c = 0
        stride = 1
        for k in range(dim):
            o = mm % 3 - 1
            mm //= 3
            ck = cellc[i, k] + o
            sh = 0.0
            if ck < 0:
                ck += ncell[k]
                sh = -box[k]
            elif ck >= ncell[k]:
                ck -= ncell[k]
                sh = box[k]
            # dr holds the shift until the pair loop overwrites it
            dr[k] = sh
            c += ck * stride
            stride *= ncell[k]
        if dim == 2:
            s0 = dr[0]
            s1 = dr[1]
            s2 = 0.0
        else:
            s0 = dr[0]
            s1 = dr[1]
            s2 = dr[2]
        j = head[c]
        while j >= 0:
            if j != i:
                dtj = t - tl[j]
                dr[0] = r[i, 0] - (r[j, 0] + v[j, 0] * dtj + s0)
                dr[1] = r[i, 1] - (r[j, 1] + v[j, 1] * dtj + s1)
                dv[0] = v[i, 0] - v[j, 0]
                dv[1] = v[i, 1] - v[j, 1]
                if dim == 3:
                    dr[2] = r[i, 2] - (r[j, 2] + v[j, 2] * dtj + s2)
                    dv[2] = v[i, 2] - v[j, 2]
                tc = collision_time(dr, dv, 0.5 * (diam[i] + diam[j]))
                if tc < best:
                    best = tc
                    partner = j
            j = nxt[j]
        # restore the shift for nothing: next offset recomputes it
    evt[i] = t + best
    evp[i] = partner
    if partner >= 0:
        evc[i] = ncoll[partner]
    else:
        evc[i] = -1
