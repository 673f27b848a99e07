"""The indexed 4-ary heap against a sorted reference."""

import numpy as np
from hypothesis import given, settings, strategies as st

from edmd.engine.queue import heap_build, heap_update


def check_heap(heap, hpos, hkey, key):
    n = heap.shape[0]
    assert np.array_equal(hpos[heap], np.arange(n))
    assert np.array_equal(hkey, key[heap])  # inline keys mirror the particles' keys
    for p in range(1, n):
        assert hkey[(p - 1) // 4] <= hkey[p]


@settings(max_examples=60, deadline=None)
@given(keys=st.lists(st.floats(0, 100, allow_nan=False) | st.just(np.inf), min_size=1, max_size=60),
       updates=st.lists(st.tuples(st.integers(0, 59), st.floats(0, 100) | st.just(np.inf)),
                        max_size=200))
def test_heap_matches_sorted_reference(keys, updates):
    key = np.array(keys, dtype=np.float64)
    n = key.shape[0]
    heap = np.zeros(n, np.int64)
    hpos = np.zeros(n, np.int64)
    hkey = np.zeros(n)
    heap_build(heap, hpos, hkey, key)
    check_heap(heap, hpos, hkey, key)
    for i, value in updates:
        i %= n
        key[i] = value
        heap_update(i, value, heap, hpos, hkey)
        check_heap(heap, hpos, hkey, key)
        assert hkey[0] == np.min(key)
    # popping in order (giving the minimum an infinite key) yields the sorted keys
    expected = sorted(key.tolist())
    out = []
    for _ in range(n):
        i = heap[0]
        out.append(hkey[0])
        key[i] = np.inf
        heap_update(i, np.inf, heap, hpos, hkey)
    assert out == expected
