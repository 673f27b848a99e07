"""The event calendar: a small 4-ary heap of the near events over a ring of time buckets (after
Paul's calendar queue, J. Comput. Phys. 221, 615 (2007)).

Every particle has one event. Its time k falls into bucket b(k) = ⌊(k − T0) / Δ⌋ (the last of
the NB buckets also takes everything later, infinite times included). Buckets below ``cur``
have been moved into the heap; an event with b(k) < cur lives in the heap, any other in the
doubly linked list of its bucket. Since b is monotone in k, every heap key is below every
bucket key, so the earliest event is the heap's root; when the heap runs empty, the next bucket
is moved in, and when only the last one is left, the ring starts again at its earliest event
with a bucket width fitted to the events in it.

Why: re-predicting the root's particle gives it a late time, which in a heap of all N events
sinks through every level, the lower ones uncached at large N (537 ns per update at N = 10⁶,
benchmarks/RESULTS.md). Here the heap holds only a few near events and stays in L1; a late
event costs one write into its bucket.

Arrays: ``queue`` (float64, NQ rows × 2): rows 0..QOFF−1 a header (heap size m, T0, Δ, cur,
and the refill cursor of :func:`prefetch_refill` with its bucket),
row QOFF + s the heap slot s (``KEY`` time, ``ID`` particle, an integer stored exactly as a
float); the four children of slot s are one 64-byte line (the table in
:mod:`edmd.engine.state` aligns
the array).
``hpos`` (int32, N × 3): [i, 0] the slot of i, or −1 − b in bucket b; [i, 1], [i, 2] the next
and previous particle of the bucket list (−1 at its ends). ``qkey`` (float64, N): the time of a
particle in a bucket. ``qhead`` (int32, NB): the first particle of each bucket (−1: empty);
its length is NB. The four arrays travel together as the group
:class:`edmd.engine.state.Calendar` (``cal`` below); :func:`edmd.engine.state.new_calendar`
allocates them.
"""

import numpy as np
from numba import int64

from .jit import kernel
from .prefetch import prefetch

QOFF = 3
KEY = 0
ID = 1
INF = np.inf

# header cells
_M = (0, 0)
_T0 = (0, 1)
_WIDTH = (1, 0)
_CUR = (1, 1)
_CURSOR = (2, 0)
_CURSOR_BUCKET = (2, 1)
#: the header cell holding the refill cursor's particle (a particle index the engine's
#: re-sort renames, :mod:`edmd.engine.storage`)
CURSOR_CELL = _CURSOR


def buckets_for(n: int) -> int:
    """Buckets for n particles: about four events per bucket, at least 8."""
    return max(8, n // 4)


@kernel(inline="always")
def _sift_up(p, i, k, queue, hpos):
    while p > 0:
        q = (p - 1) >> 2
        kq = queue[QOFF + q, KEY]
        if kq <= k:
            break
        j = int64(queue[QOFF + q, ID])
        queue[QOFF + p, KEY] = kq
        queue[QOFF + p, ID] = j
        hpos[j, 0] = p
        p = q
    queue[QOFF + p, KEY] = k
    queue[QOFF + p, ID] = i
    hpos[i, 0] = p


@kernel(inline="always")
def _smallest_child(queue, c, n):
    """The slot and key of the smallest of the children c … c+3 (those below n). With all four
    present, a tournament of selects instead of three unpredictable branches; ties go to the
    lower slot either way."""
    if c + 3 < n:
        k0 = queue[QOFF + c, KEY]
        k1 = queue[QOFF + c + 1, KEY]
        k2 = queue[QOFF + c + 2, KEY]
        k3 = queue[QOFF + c + 3, KEY]
        b01 = c if k0 <= k1 else c + 1
        m01 = min(k0, k1)
        b23 = c + 2 if k2 <= k3 else c + 3
        m23 = min(k2, k3)
        return (b01 if m01 <= m23 else b23), min(m01, m23)
    best = c
    kb = queue[QOFF + c, KEY]
    for cc in range(c + 1, n):
        kc = queue[QOFF + cc, KEY]
        if kc < kb:
            best = cc
            kb = kc
    return best, kb


@kernel(inline="always")
def _sift_down(p, i, k, queue, hpos, n):
    while True:
        c = 4 * p + 1
        if c >= n:
            break
        best, kb = _smallest_child(queue, c, n)
        if kb >= k:
            break
        j = int64(queue[QOFF + best, ID])
        queue[QOFF + p, KEY] = kb
        queue[QOFF + p, ID] = j
        hpos[j, 0] = p
        p = best
    queue[QOFF + p, KEY] = k
    queue[QOFF + p, ID] = i
    hpos[i, 0] = p


@kernel(inline="always")
def _heap_move(p, i, k, queue, hpos, m):
    """Put particle i with time k into heap slot p (of a heap of size m) and restore the heap:
    up if its parent is later, else down."""
    if p > 0 and queue[QOFF + ((p - 1) >> 2), KEY] > k:
        _sift_up(p, i, k, queue, hpos)
    else:
        _sift_down(p, i, k, queue, hpos, m)


@kernel(inline="always")
def _heap_insert(i, k, queue, hpos):
    m = int64(queue[_M])
    queue[_M] = m + 1
    _sift_up(m, i, k, queue, hpos)


@kernel(inline="always")
def _heap_remove(i, queue, hpos):
    """Take particle i out of the heap (the last slot fills its place)."""
    p = hpos[i, 0]
    m = int64(queue[_M]) - 1
    queue[_M] = m
    if p != m:
        _heap_move(p, int64(queue[QOFF + m, ID]), queue[QOFF + m, KEY], queue, hpos, m)


@kernel(inline="always")
def _bucket_of(k, queue, nbuckets):
    """b(k) among nbuckets buckets, the last for everything beyond the ring (and for inf and
    NaN)."""
    x = (k - queue[_T0]) / queue[_WIDTH]
    if x < nbuckets - 1:
        return max(int64(x), 0)
    return nbuckets - 1


@kernel(inline="always")
def _bucket_insert(i, k, b, hpos, qkey, qhead):
    h = qhead[b]
    hpos[i, 0] = -1 - b
    hpos[i, 1] = h
    hpos[i, 2] = -1
    if h >= 0:
        hpos[h, 2] = i
    qhead[b] = i
    qkey[i] = k


@kernel(inline="always")
def _bucket_remove(i, hpos, qhead):
    b = -1 - hpos[i, 0]
    nx = hpos[i, 1]
    pv = hpos[i, 2]
    if pv >= 0:
        hpos[pv, 1] = nx
    else:
        qhead[b] = nx
    if nx >= 0:
        hpos[nx, 2] = pv


@kernel(error_model="numpy")
def _restart(queue, hpos, qkey, qhead):
    """Start the ring again at the earliest event of the last bucket (which then holds all
    events: the heap is empty, every other bucket spent), with Δ such that the ring spans
    twice the mean time ahead; False if nothing finite is left."""
    nb = qhead.shape[0]
    j = qhead[nb - 1]
    kmin = INF
    total = 0.0
    count = 0
    while j >= 0:
        k = qkey[j]
        if k < INF:
            kmin = min(kmin, k)
            total += k
            count += 1
        j = hpos[j, 1]
    if count == 0:
        return False
    width = 2.0 * (total / count - kmin) / nb
    if not (width > 0.0 and width < INF):
        width = 1.0
    j = qhead[nb - 1]
    qhead[nb - 1] = -1
    queue[_T0] = kmin
    queue[_WIDTH] = width
    queue[_CUR] = 0
    while j >= 0:
        nx = hpos[j, 1]
        k = qkey[j]
        if k != k:
            # NaN (a breakdown): into the heap, where the loop sees it
            _heap_insert(j, k, queue, hpos)
        else:
            _bucket_insert(j, k, _bucket_of(k, queue, nb), hpos, qkey, qhead)
        j = nx
    return True


@kernel()
def _refill(queue, hpos, qkey, qhead):
    """Move the next buckets into the empty heap until it holds an event (or none is left)."""
    nb = qhead.shape[0]
    while queue[_M] == 0:
        cur = int64(queue[_CUR])
        if cur >= nb - 1:
            if not _restart(queue, hpos, qkey, qhead):
                return
            continue
        j = qhead[cur]
        qhead[cur] = -1
        queue[_CUR] = cur + 1
        while j >= 0:
            nx = hpos[j, 1]
            _heap_insert(j, qkey[j], queue, hpos)
            j = nx


@kernel(error_model="numpy")
def heap_build(cal, key):
    """The calendar over all particles 0..N-1 with times ``key``."""
    queue, hpos, qkey, qhead = cal.queue, cal.hpos, cal.qkey, cal.qhead
    n = key.shape[0]
    nb = qhead.shape[0]
    queue[:QOFF, :] = 0.0
    queue[_WIDTH] = 1.0  # until the first restart fits it (kept if no time is finite)
    qhead[:] = -1
    for i in range(n):
        # all into the last bucket; the restart below spreads them over the ring
        _bucket_insert(i, key[i], nb - 1, hpos, qkey, qhead)
    queue[_CUR] = nb - 1
    _refill(queue, hpos, qkey, qhead)


@kernel(inline="always")
def heap_update(i, k, cal):
    """Give particle i the event time k."""
    queue, hpos, qkey, qhead = cal.queue, cal.hpos, cal.qkey, cal.qhead
    b = _bucket_of(k, queue, qhead.shape[0])
    to_heap = b < int64(queue[_CUR])
    p = hpos[i, 0]
    if p >= 0:
        if to_heap:
            _heap_move(p, i, k, queue, hpos, int64(queue[_M]))
            return
        _heap_remove(i, queue, hpos)
    else:
        _bucket_remove(i, hpos, qhead)
    if to_heap:
        _heap_insert(i, k, queue, hpos)
    else:
        _bucket_insert(i, k, b, hpos, qkey, qhead)


@kernel(inline="always")
def heap_top(cal):
    """The particle with the earliest event and its time ((0, inf) if no event is left)."""
    queue, hpos, qkey, qhead = cal.queue, cal.hpos, cal.qkey, cal.qhead
    if queue[_M] == 0:
        _refill(queue, hpos, qkey, qhead)
        if queue[_M] == 0:
            return int64(0), INF
    return int64(queue[QOFF, ID]), queue[QOFF, KEY]


@kernel(inline="always")
def likely_next(queue):
    """The particle of the earliest child of the root (-1 if the heap has no second event):
    after the root's particle is re-predicted, this is most often the next event."""
    m = int64(queue[_M])
    if m < 2:
        return -1
    best, _ = _smallest_child(queue, 1, m)
    return int64(queue[QOFF + best, ID])


@kernel(inline="always")
def prefetch_refill(steps, cal):
    """Walk ``steps`` members further along the list of bucket ``cur``, the next to move into
    the heap, and ask for each member's lines.

    Moving a bucket into the heap follows its list, one dependent cache miss per member at
    large N (every event passes through it once). Called at every event, the cursor has walked
    the list by the time it is needed, so the move finds it in cache. Only a hint, never a
    change of the calendar: a cursor that lost its list (its particle was re-timed) waits for
    the next bucket, and one read from an older checkpoint (header cells zero) is harmless.
    """
    queue, hpos, qhead = cal.queue, cal.hpos, cal.qhead
    cur = int64(queue[_CUR])
    if cur >= qhead.shape[0] - 1:
        return
    c = int64(queue[_CURSOR])
    on_cur = int64(queue[_CURSOR_BUCKET]) == cur
    for _ in range(steps):
        if not on_cur:
            c = qhead[cur]
            on_cur = True
        elif c >= 0 and c < hpos.shape[0] and hpos[c, 0] == -1 - cur:
            c = hpos[c, 1]
        else:
            c = -1
        if c >= 0:
            prefetch(hpos, c)
            prefetch(cal.qkey, c)
    queue[_CURSOR] = c
    queue[_CURSOR_BUCKET] = cur


@kernel()
def shift_keys(cal, dt):
    """Subtract dt from every event time (the order, the heap and the buckets are unchanged:
    T0 moves with them)."""
    queue, qkey = cal.queue, cal.qkey
    m = int64(queue[_M])
    for s in range(QOFF, QOFF + m):
        queue[s, KEY] -= dt
    for i in range(qkey.shape[0]):
        qkey[i] -= dt
    queue[_T0] -= dt
