import numpy as np
import pytest

import edmd


@pytest.fixture(params=[2, 3], ids=["2d", "3d"])
def dim(request):
    return request.param


def small_state(dim, n=None, eta=0.2, seed=0, **kw):
    n = n or (200 if dim == 2 else 250)
    return edmd.State.random(n=n, dim=dim, packing_fraction=eta, seed=seed, **kw)


def same_arrays(sim_a, sim_b):
    """True if two simulations hold bit-identical engine state."""
    a, b = sim_a._a, sim_b._a
    return all(np.array_equal(a[k], b[k]) for k in a)
