"""The indexed heap against a sorted reference."""

import numpy as np
from hypothesis import given, settings, strategies as st

from edmd.engine.queue import heap_build, heap_update


def check_heap(heap, hpos, key):
    n = heap.shape[0]
    assert np.array_equal(hpos[heap], np.arange(n))
    for p in range(1, n):
        assert key[heap[(p - 1) // 2]] <= key[heap[p]]


@settings(max_examples=60, deadline=None)
@given(keys=st.lists(st.floats(0, 100, allow_nan=False) | st.just(np.inf), min_size=1, max_size=60),
       updates=st.lists(st.tuples(st.integers(0, 59), st.floats(0, 100) | st.just(np.inf)),
                        max_size=200))
def test_heap_matches_sorted_reference(keys, updates):
    key = np.array(keys, dtype=np.float64)
    n = key.shape[0]
    heap = np.zeros(n, np.int64)
    hpos = np.zeros(n, np.int64)
    heap_build(heap, hpos, key)
    check_heap(heap, hpos, key)
    for i, value in updates:
        i %= n
        key[i] = value
        heap_update(i, heap, hpos, key)
        check_heap(heap, hpos, key)
        assert key[heap[0]] == np.min(key)
    # popping in order (setting the minimum to inf) yields the sorted keys
    expected = sorted(key.tolist())
    out = []
    for _ in range(n):
        i = heap[0]
        out.append(key[i])
        key[i] = np.inf
        heap_update(i, heap, hpos, key)
    assert out == expected
