"""The event calendar: an indexed 4-ary min-heap of particles with the keys stored inline.

``heap[p]`` is the particle at heap slot p, ``hkey[p]`` its event time (a copy kept beside it, so
sifting compares contiguous keys instead of chasing a per-particle key through memory), and
``hpos[i]`` the slot of particle i. A 4-ary heap halves the depth of a binary one and its four
children share a cache line. Update of one key is O(log N); ties keep a deterministic order.
"""

from numba import njit


@njit(cache=True)
def _sift_up(p, i, k, heap, hpos, hkey):
    while p > 0:
        q = (p - 1) >> 2
        if hkey[q] <= k:
            break
        j = heap[q]
        heap[p] = j
        hkey[p] = hkey[q]
        hpos[j] = p
        p = q
    heap[p] = i
    hkey[p] = k
    hpos[i] = p


@njit(cache=True)
def _sift_down(p, i, k, heap, hpos, hkey):
    n = heap.shape[0]
    while True:
        c = 4 * p + 1
        if c >= n:
            break
        best = c
        kb = hkey[c]
        end = min(c + 4, n)
        for cc in range(c + 1, end):
            if hkey[cc] < kb:
                best = cc
                kb = hkey[cc]
        if kb >= k:
            break
        j = heap[best]
        heap[p] = j
        hkey[p] = kb
        hpos[j] = p
        p = best
    heap[p] = i
    hkey[p] = k
    hpos[i] = p


@njit(cache=True)
def heap_build(heap, hpos, hkey, key):
    """Heap over all particles 0..N-1 with keys ``key`` (Floyd's O(N) construction)."""
    n = heap.shape[0]
    for i in range(n):
        heap[i] = i
        hkey[i] = key[i]
        hpos[i] = i
    for p in range((n - 2) // 4, -1, -1):
        _sift_down(p, heap[p], hkey[p], heap, hpos, hkey)


@njit(cache=True)
def heap_update(i, k, heap, hpos, hkey):
    """Give particle i the key k and restore the heap."""
    p = hpos[i]
    if p > 0 and hkey[(p - 1) >> 2] > k:
        _sift_up(p, i, k, heap, hpos, hkey)
    else:
        _sift_down(p, i, k, heap, hpos, hkey)
