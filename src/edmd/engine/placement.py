"""Compiled helpers for building and checking states: overlap search and random sequential
addition (RSA), both O(N) on a cell grid of side >= the largest diameter.

Positions are in [0, L) per axis; contact distance of i and j is (d_i + d_j) / 2.
"""

import numpy as np
from numba import njit

from .cells import grid_shape


@njit(cache=True)
def _cell_index(x, box, ncell):
    dim = box.shape[0]
    c = 0
    stride = 1
    for k in range(dim):
        ck = int(np.floor(x[k] / box[k] * ncell[k]))
        if ck >= ncell[k]:
            ck = ncell[k] - 1
        if ck < 0:
            ck = 0
        c += ck * stride
        stride *= ncell[k]
    return c


@njit(cache=True)
def _neighbour_cell(cc, m, ncell):
    """Linear index of the m-th of the 3^d cells around cell coordinates cc (periodic)."""
    c = 0
    stride = 1
    for k in range(ncell.shape[0]):
        o = m % 3 - 1
        m //= 3
        c += ((cc[k] + o) % ncell[k]) * stride
        stride *= ncell[k]
    return c


@njit(cache=True)
def _pair_gap(r, i, xj, diam_i, diam_j, box):
    """Squared distance between r[i] and point xj (minimum image) and squared contact distance."""
    dim = box.shape[0]
    d2 = 0.0
    for k in range(dim):
        dx = r[i, k] - xj[k]
        dx -= box[k] * np.round(dx / box[k])
        d2 += dx * dx
    s = 0.5 * (diam_i + diam_j)
    return d2, s * s


@njit(cache=True)
def _search_cells(diam, box):
    """Cells per axis of the grid that finds overlaps: no narrower than the widest particle
    (so the 3^d neighbourhood finds every overlap) and no more of them than particles (a
    very dilute box would otherwise ask for a grid of its volume in diameters: 10⁹ cells for
    300 spheres at η = 10⁻⁷). What the search finds does not depend on the grid."""
    n = diam.shape[0]
    dim = box.shape[0]
    dmax = 0.0
    for i in range(n):
        dmax = max(dmax, diam[i])
    volume = 1.0
    for k in range(dim):
        volume *= box[k]
    ncell, _ = grid_shape(box, max(dmax, (volume / max(n, 1)) ** (1.0 / dim)))
    return ncell


@njit(cache=True)
def find_overlap(r, diam, box, rel_tol):
    """First pair (i, j) with |r_i - r_j| < (1 - rel_tol) σ_ij, or (-1, -1) if none.

    Uses a cell grid; each axis must hold >= 3 cells of side >= max(diam) (or the whole box is
    searched pairwise when it does not, which is only the case for tiny systems).
    """
    n, dim = r.shape
    ncell = _search_cells(diam, box)
    small = False
    for k in range(dim):
        if ncell[k] < 3:
            small = True
    if small:
        for i in range(n):
            for j in range(i + 1, n):
                d2, s2 = _pair_gap(r, i, r[j], diam[i], diam[j], box)
                if d2 < s2 * (1.0 - rel_tol) ** 2:
                    return i, j
        return -1, -1
    total = 1
    for k in range(dim):
        total *= ncell[k]
    head = -np.ones(total, np.int64)
    nxt = -np.ones(n, np.int64)
    for i in range(n):
        c = _cell_index(r[i], box, ncell)
        nxt[i] = head[c]
        head[c] = i
    noff = 3**dim
    cc = np.empty(dim, np.int64)
    for i in range(n):
        # cell coordinates of i
        for k in range(dim):
            ck = int(np.floor(r[i, k] / box[k] * ncell[k]))
            cc[k] = min(max(ck, 0), ncell[k] - 1)
        for m in range(noff):
            j = head[_neighbour_cell(cc, m, ncell)]
            while j >= 0:
                if j > i:
                    d2, s2 = _pair_gap(r, i, r[j], diam[i], diam[j], box)
                    if d2 < s2 * (1.0 - rel_tol) ** 2:
                        return i, j
                j = nxt[j]
    return -1, -1


@njit(cache=True)
def random_sequential_addition(diam, box, seed, max_attempts):
    """Place particles one by one at uniform random points, rejecting overlaps.

    Returns (positions, number placed). Placement stops early when one particle fails
    ``max_attempts`` times in a row. Uses Numba's own generator seeded with ``seed``, so the
    result depends only on the arguments.
    """
    # compiled code has only NumPy's legacy generator (Numba keeps its own state for it)
    np.random.seed(seed)  # noqa: NPY002
    n = diam.shape[0]
    dim = box.shape[0]
    ncell = _search_cells(diam, box)
    total = 1
    for k in range(dim):
        total *= ncell[k]
    head = -np.ones(total, np.int64)
    nxt = -np.ones(n, np.int64)
    r = np.zeros((n, dim))
    x = np.empty(dim)
    cc = np.empty(dim, np.int64)
    noff = 3**dim
    small = False
    for k in range(dim):
        if ncell[k] < 3:
            small = True
    for i in range(n):
        placed = False
        for _attempt in range(max_attempts):
            for k in range(dim):
                x[k] = np.random.random() * box[k]  # noqa: NPY002
            ok = True
            if small:
                for j in range(i):
                    d2, s2 = _pair_gap(r, j, x, diam[j], diam[i], box)
                    if d2 < s2:
                        ok = False
                        break
            else:
                for k in range(dim):
                    ck = int(np.floor(x[k] / box[k] * ncell[k]))
                    cc[k] = min(max(ck, 0), ncell[k] - 1)
                for m in range(noff):
                    if not ok:
                        break
                    j = head[_neighbour_cell(cc, m, ncell)]
                    while j >= 0:
                        d2, s2 = _pair_gap(r, j, x, diam[j], diam[i], box)
                        if d2 < s2:
                            ok = False
                            break
                        j = nxt[j]
            if ok:
                for k in range(dim):
                    r[i, k] = x[k]
                c = _cell_index(x, box, ncell)
                nxt[i] = head[c]
                head[c] = i
                placed = True
                break
        if not placed:
            return r, i
    return r, n
