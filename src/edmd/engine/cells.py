"""The cell grid: ncell[k] >= 3 cells of width cellw[k] >= the largest contact distance per axis.

Each particle belongs to one cell, stored as per-axis coordinates ``cellc[i, k]``; cells hold
doubly linked lists (``head``, ``nxt``, ``prv``) so that a move is O(1). A particle stays in its
cell until its cell-crossing event, so the cell a particle is listed in is always the one its
(delayed) trajectory is in.
"""

import numpy as np
from numba import njit

from .layout import V, X

INF = np.inf


@njit(cache=True)
def grid_shape(box, cell_min):
    """Cells per axis: as many as fit with width >= cell_min."""
    dim = box.shape[0]
    ncell = np.empty(dim, np.int64)
    cellw = np.empty(dim)
    for k in range(dim):
        ncell[k] = max(1, int(np.floor(box[k] / cell_min)))
        cellw[k] = box[k] / ncell[k]
    return ncell, cellw


@njit(cache=True)
def linear_index(cellc, i, ncell):
    c = 0
    stride = 1
    for k in range(ncell.shape[0]):
        c += cellc[i, k] * stride
        stride *= ncell[k]
    return c


@njit(cache=True)
def cell_of(P, i, cellw, ncell, out):
    """Store in out[i] the cell coordinates of particle i's position (clamped into the grid)."""
    for k in range(ncell.shape[0]):
        ck = int(np.floor(P[i, X + k] / cellw[k]))
        if ck < 0:
            ck = 0
        if ck >= ncell[k]:
            ck = ncell[k] - 1
        out[i, k] = ck


@njit(cache=True)
def cell_insert(i, c, head, nxt, prv):
    j = head[c]
    nxt[i] = j
    prv[i] = -1
    if j >= 0:
        prv[j] = i
    head[c] = i


@njit(cache=True)
def cell_remove(i, c, head, nxt, prv):
    p = prv[i]
    q = nxt[i]
    if p >= 0:
        nxt[p] = q
    else:
        head[c] = q
    if q >= 0:
        prv[q] = p
    nxt[i] = -1
    prv[i] = -1


@njit(cache=True)
def build_cells(P, cellc, head, nxt, prv, cellw, ncell):
    head[:] = -1
    for i in range(P.shape[0]):
        cell_of(P, i, cellw, ncell, cellc)
        cell_insert(i, linear_index(cellc, i, ncell), head, nxt, prv)


@njit(cache=True)
def crossing_time(P, cellc, i, cellw):
    """Time until particle i (position at its own clock) leaves its cell, and the wall code.

    Wall code w = 2k + 1 for the upper wall of axis k, 2k for the lower one; -1 if never.
    A particle found (by round-off) already past its wall crosses at once.
    """
    best = INF
    code = -1
    for k in range(cellw.shape[0]):
        vk = P[i, V + k]
        if vk > 0.0:
            t = ((cellc[i, k] + 1) * cellw[k] - P[i, X + k]) / vk
            w = 2 * k + 1
        elif vk < 0.0:
            t = (cellc[i, k] * cellw[k] - P[i, X + k]) / vk
            w = 2 * k
        else:
            continue
        if t < 0.0:
            t = 0.0
        if t < best:
            best = t
            code = w
    return best, code
