"""The event calendar: an indexed binary min-heap of particles keyed by their event time.

``heap[p]`` is the particle at heap slot p, ``hpos[i]`` the slot of particle i, ``key[i]`` the
event time. Update of one key is O(log N); ties keep a deterministic order.
"""

from numba import njit


@njit(cache=True)
def _sift_up(p, heap, hpos, key):
    i = heap[p]
    k = key[i]
    while p > 0:
        q = (p - 1) >> 1
        j = heap[q]
        if key[j] <= k:
            break
        heap[p] = j
        hpos[j] = p
        p = q
    heap[p] = i
    hpos[i] = p


@njit(cache=True)
def _sift_down(p, heap, hpos, key):
    n = heap.shape[0]
    i = heap[p]
    k = key[i]
    while True:
        c = 2 * p + 1
        if c >= n:
            break
        if c + 1 < n and key[heap[c + 1]] < key[heap[c]]:
            c += 1
        j = heap[c]
        if key[j] >= k:
            break
        heap[p] = j
        hpos[j] = p
        p = c
    heap[p] = i
    hpos[i] = p


@njit(cache=True)
def heap_build(heap, hpos, key):
    """Heap over all particles 0..N-1 (Floyd's O(N) construction)."""
    n = heap.shape[0]
    for i in range(n):
        heap[i] = i
        hpos[i] = i
    for p in range(n // 2 - 1, -1, -1):
        _sift_down(p, heap, hpos, key)


@njit(cache=True)
def heap_update(i, heap, hpos, key):
    """Restore the heap after key[i] changed."""
    p = hpos[i]
    if p > 0 and key[heap[(p - 1) >> 1]] > key[i]:
        _sift_up(p, heap, hpos, key)
    else:
        _sift_down(p, heap, hpos, key)
