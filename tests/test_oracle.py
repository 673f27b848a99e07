"""The compiled engine against the brute-force oracle (edmd.reference), collision by collision.

Small random, tie-free systems; about 2 collisions per particle, where chaos has amplified
round-off by only ~e^2 per particle, so sequences, times and states must agree to 1e-9.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st, HealthCheck

import edmd
from edmd import reference


def engine_sequence(state, restitution, collisions):
    sim = edmd.Simulation(state, restitution=restitution)
    times, pairs = [], []
    counts = sim.particle_collisions
    for _ in range(collisions):
        sim.run(collisions=1)
        new = sim.particle_collisions
        pairs.append(tuple(np.flatnonzero(new != counts)))
        times.append(sim.time)
        counts = new
    return np.array(times), np.array(pairs), sim


def assert_agree(state, restitution, collisions):
    ref = reference.run(state, restitution=restitution, collisions=collisions)
    times, pairs, sim = engine_sequence(state, restitution, collisions)
    np.testing.assert_array_equal(pairs, ref.pairs)
    np.testing.assert_allclose(times, ref.times, rtol=1e-9, atol=1e-9)
    end = sim.state
    dr = end.positions - ref.state.positions
    dr -= end.box * np.round(dr / end.box)
    assert np.max(np.abs(dr)) < 1e-9
    np.testing.assert_allclose(end.velocities, ref.state.velocities, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(end.images, ref.state.images)
    assert sim.dissipated_energy == pytest.approx(ref.dissipated, rel=1e-9, abs=1e-12)
    assert sim.virial_sum == pytest.approx(ref.virial, rel=1e-9)


@pytest.mark.parametrize("eps", [1.0, 0.8])
@pytest.mark.parametrize("poly", [False, True], ids=["mono", "poly"])
def test_engine_matches_oracle(dim, eps, poly):
    n = 24 if dim == 2 else 30
    rng = np.random.default_rng(17)
    kw = {}
    if poly:
        kw = dict(diameters=rng.uniform(0.6, 1.4, n), masses=rng.uniform(0.3, 3.0, n))
    state = edmd.State.random(n=n, dim=dim, packing_fraction=0.25 if dim == 2 else 0.15,
                              seed=int(rng.integers(1 << 30)), **kw)
    assert_agree(state, eps, n)  # 2 collisions per particle


@pytest.mark.parametrize("model", [edmd.TC(0.6, 0.05), edmd.Viscoelastic.from_restitution(0.8, 1.0)],
                         ids=["tc", "viscoelastic"])
def test_engine_matches_oracle_models(model):
    state = edmd.State.random(n=20, dim=2, packing_fraction=0.3, seed=3)
    assert_agree(state, model, 30)


def test_engine_matches_oracle_rectangular_dilute():
    # a long thin box and a dilute gas: pairs meet through periodic images
    state = edmd.State.random(n=10, dim=2, box=(40.0, 6.0), seed=8)
    assert_agree(state, 0.9, 10)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), dim=st.sampled_from([2, 3]),
       eta=st.floats(0.02, 0.3), eps=st.sampled_from([1.0, 0.95, 0.5]),
       n=st.integers(2, 16))
def test_random_small_systems_match_oracle(seed, dim, eta, eps, n):
    eta = min(eta, 0.2) if dim == 3 else eta
    try:
        state = edmd.State.random(n=n, dim=dim, packing_fraction=eta, seed=seed)
    except edmd.InvalidStateError:
        return  # box below 3 diameters for tiny n: rejected by design
    assert_agree(state, eps, n)
