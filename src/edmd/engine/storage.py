"""Storage order of the particles: the Morton (Z-order) curve through their cells, and the
exact re-sort of a running engine along it.

Particles that are neighbours in space should be neighbours in memory, so that a prediction's
loads hit few cache lines. A new run stores them in Morton order; as they move, that order
decays. :func:`resort` restores it in the middle of a run without changing anything the
dynamics sees: every per-particle row moves with its particle, every stored particle index
(partners, cell lists, calendar, neighbour lists) is renamed, the event times stay as they
are, and no event is predicted again. (Lists keep their members' order by name only, so a tie
between two exactly equal event times may be broken the other way.)

Called between chunks at fixed collision counts (the loop stops for it), so that its cost,
O(N log N), is paid once per many collisions. The keys, the moves of the rows and the renames
are small kernels: with NumPy (fancy indexing copies a 2-D array's rows one at a time, and the
key took a pass over whole arrays per bit) a re-sort of 10⁶ disks took 0.57 s, with them
0.22 s, and at that size one comes every 5 collisions per particle (benchmarks/RESULTS.md).
"""

import numpy as np

from .jit import kernel
from .queue import CURSOR_CELL, ID, QOFF

#: rows are particles (they move with their particle)
_ROWS = (
    "P",
    "mass",
    "ncoll",
    "tlast",
    "burst",
    "images",
    "order",
    "spin",
    "cellc",
    "nxt",
    "prv",
    "centre",
    "nbr",
    "count",
    "evp",
    "evc",
    "kick_at",
    "cand",
    "hpos",
    "qkey",
)


@kernel()
def _interleave_bits(cells, bits, key):
    """key[i]: the bits of cells[i, 0 … d−1] interleaved, bit b of axis k at b d + k."""
    dim = cells.shape[1]
    for i in range(cells.shape[0]):
        z = 0
        for b in range(bits):
            for k in range(dim):
                z |= ((cells[i, k] >> b) & 1) << (b * dim + k)
        key[i] = z


@kernel()
def _gather_rows(a, perm, out):
    """out[i, :] = a[perm[i], :] for 2-D arrays (1-D ones come as one column)."""
    for i in range(perm.shape[0]):
        p = perm[i]
        for k in range(a.shape[1]):
            out[i, k] = a[p, k]


def morton_key(cells: np.ndarray, ncell: np.ndarray) -> np.ndarray:
    """The Morton (Z-order) key of non-negative integer cell coordinates ``cells`` (N, d)."""
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    key = np.empty(cells.shape[0], np.int64)
    bits = int(np.ceil(np.log2(max(int(np.max(ncell)), 2))))
    _interleave_bits(cells, bits, key)
    return key


def _permute_rows(a: np.ndarray, perm: np.ndarray) -> None:
    """a[...] = a[perm], in place of a's memory (its alignment stays); ``a`` is contiguous,
    as every engine array is (a reshaped copy would take the new order instead of ``a``)."""
    assert a.flags.c_contiguous
    rows = a.reshape(a.shape[0], -1)
    out = np.empty_like(rows)
    _gather_rows(rows, perm, out)
    rows[...] = out


def spatial_order(positions, cellw, ncell) -> np.ndarray:
    """Particle indices sorted along a Morton curve through the cells of ``positions``."""
    cells = np.minimum((positions // cellw).astype(np.int64), ncell - 1)
    return np.argsort(morton_key(np.maximum(cells, 0), ncell), kind="stable")


@kernel()
def _rename(a, inv):
    """Replace, in place, every particle index (entry >= 0) of the 1-D array ``a`` by its new
    name ``inv[a[i]]`` (``a`` may hold them as floats, as the candidates' column does)."""
    for i in range(a.shape[0]):
        j = a[i]
        if j >= 0:
            a[i] = inv[int(j)]


def resort(arrays: dict) -> None:
    """Re-store the engine ``arrays`` (by the names of :data:`edmd.engine.state.FIELDS`) in
    Morton order of the particles' current cells, in place of the arrays' contents."""
    n = arrays["P"].shape[0]
    perm = np.argsort(morton_key(arrays["cellc"], arrays["ncell"]), kind="stable")
    if np.array_equal(perm, np.arange(n)):
        return
    inv = np.empty(n, np.int64)
    inv[perm] = np.arange(n)
    for name in _ROWS:
        a = arrays[name]
        if a.shape[0] == n:  # the neighbour arrays have no rows in the cell scheme
            _permute_rows(a, perm)
    # the particle indices stored in the arrays
    _rename(arrays["evp"], inv)
    for name in ("head", "nxt", "prv", "qhead", "engine_of"):
        _rename(arrays[name], inv)
    hpos = arrays["hpos"]
    _rename(hpos[:, 1], inv)
    _rename(hpos[:, 2], inv)
    _rename(arrays["cand"][:, 1], inv)
    nbr, count = arrays["nbr"], arrays["count"]
    if nbr.shape[0] == n and nbr.shape[1] > 0:
        used = np.arange(nbr.shape[1])[None, :] < count[:, None]
        nbr[used] = inv[nbr[used]]
    queue = arrays["queue"]
    _rename(queue[QOFF : QOFF + int(queue[0, 0]), ID], inv)
    cursor = int(queue[CURSOR_CELL])
    if 0 <= cursor < n:
        queue[CURSOR_CELL] = inv[cursor]
