"""Storage order of the particles: the Morton (Z-order) curve through their cells, and the
exact re-sort of a running engine along it.

Particles that are neighbours in space should be neighbours in memory, so that a prediction's
loads hit few cache lines. A new run stores them in Morton order; as they move, that order
decays. :func:`resort` restores it in the middle of a run without changing anything the
dynamics sees: every per-particle row moves with its particle, every stored particle index
(partners, cell lists, calendar, neighbour lists) is renamed, the event times stay as they
are, and no event is predicted again. (Lists keep their members' order by name only, so a tie
between two exactly equal event times may be broken the other way.)

Plain NumPy, called between chunks at fixed collision counts (the loop stops for it), so that
its cost, O(N log N), is paid once per many collisions.
"""

import numpy as np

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


def morton_key(cells: np.ndarray, ncell: np.ndarray) -> np.ndarray:
    """The Morton (Z-order) key of integer cell coordinates ``cells`` (N, d)."""
    cells = np.asarray(cells, np.int64)
    key = np.zeros(cells.shape[0], np.int64)
    dim = cells.shape[1]
    bits = int(np.ceil(np.log2(max(int(np.max(ncell)), 2))))
    for b in range(bits):
        for k in range(dim):
            key |= ((cells[:, k] >> b) & 1) << (b * dim + k)
    return key


def spatial_order(positions, cellw, ncell) -> np.ndarray:
    """Particle indices sorted along a Morton curve through the cells of ``positions``."""
    cells = np.minimum((positions // cellw).astype(np.int64), ncell - 1)
    return np.argsort(morton_key(np.maximum(cells, 0), ncell), kind="stable")


def _rename(a: np.ndarray, inv: np.ndarray) -> None:
    """Replace, in place, every particle index (entries >= 0) of ``a`` by its new name."""
    mask = a >= 0
    a[mask] = inv[a[mask]]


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
            a[...] = a[perm]
    # the particle indices stored in the arrays
    _rename(arrays["evp"], inv)
    for name in ("head", "nxt", "prv", "qhead", "engine_of"):
        _rename(arrays[name], inv)
    _rename(arrays["hpos"][:, 1:], inv)
    cand = arrays["cand"][:, 1]
    known = cand >= 0
    cand[known] = inv[cand[known].astype(np.int64)]
    nbr, count = arrays["nbr"], arrays["count"]
    if nbr.shape[0] == n and nbr.shape[1] > 0:
        used = np.arange(nbr.shape[1])[None, :] < count[:, None]
        nbr[used] = inv[nbr[used]]
    queue = arrays["queue"]
    m = int(queue[0, 0])
    heap_ids = queue[QOFF : QOFF + m, ID].astype(np.int64)
    queue[QOFF : QOFF + m, ID] = inv[heap_ids]
    cursor = int(queue[CURSOR_CELL])
    if 0 <= cursor < n:
        queue[CURSOR_CELL] = inv[cursor]
