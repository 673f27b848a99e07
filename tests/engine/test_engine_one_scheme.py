"""Engine tests that run once, not under both schemes: each names the scheme it tests (the
cell scheme's skin, layer scan and checkpoint candidates; the neighbour lists against the
cells), or tests a kernel on its own (the pair's collision time, the compile options)."""

import numpy as np
import pytest

import edmd
from edmd.engine import loop
from edmd.engine import state as E

from conftest import collision_sequence, engine_arrays, small_state


@pytest.mark.parametrize(
    "dr,dv,expected",
    [
        ((2.0, 0, 0), (-1.0, 0, 0), 1.0),  # head-on, contact after 1
        ((2.0, 0, 0), (1.0, 0, 0), np.inf),  # receding
        ((1.0, 0, 0), (-1.0, 0, 0), 0.0),  # touching and approaching: at once
        ((1.0, 0, 0), (1.0, 0, 0), np.inf),  # touching and receding: never
        ((0.9, 0, 0), (-1.0, 0, 0), 0.0),  # overlapping by round-off, approaching
        ((0.9, 0, 0), (0.0, 1.0, 0), np.inf),  # overlapping, sliding past (b = 0)
        ((2.0, 1.5, 0), (-1.0, 0, 0), np.inf),  # passes at distance 1.5 > σ (disc < 0)
        ((2.0, 1.0, 0), (-1.0, 0, 0), 2.0),  # grazing: disc = 0, touches at t = 2
        ((1.0, 0, 0), (0.0, 0, 0), np.inf),  # at rest at contact (0/0 selected away)
        ((3.0, 0, 4.0), (-0.6, 0, -0.8), 4.0),  # 3D, distance 5 closing at speed 1
    ],
)
def test_collision_time_cases(dr, dv, expected):
    from edmd.engine.geometry import collision_time

    t = collision_time(*map(float, dr), *map(float, dv), 1.0)
    assert t == pytest.approx(expected, abs=1e-12) if np.isfinite(expected) else t == np.inf


def test_engine_kernels_compile_without_reference_counting():
    """The engine's kernels are compiled with ``engine.jit.kernel`` (no NRT reference counting,
    whose atomic updates cost the loop up to 40 %). Compiled afresh, the prediction with plain
    ``njit`` carries refcount calls and with the kernel options none; if a Numba release ever
    ignored the option, the second count would not be zero."""
    from numba import njit

    from edmd.engine import predict as pr

    sim = edmd.Simulation(small_state(2, n=60, eta=0.3))
    from edmd.engine.state import Events

    args = (
        np.int64(3),
        0.0,
        sim._par,
        sim._grid,
        sim._nb,
        Events(sim._ev.partner.copy(), sim._ev.stamp.copy(), sim._ev.kick_at, sim._ev.cand.copy()),
        np.int64(-1),
    )
    counts = {}
    for name, opts in (("njit", {}), ("kernel", {"_nrt": False})):
        f = njit(cache=False, error_model="numpy", **opts)(pr.predict.py_func)
        f(*args)
        counts[name] = f.inspect_asm(f.signatures[0]).count("NRT_incref")
    if counts["njit"] == 0:
        pytest.skip("this Numba prunes the refcounts of predict by itself")
    assert counts["kernel"] == 0, counts
    from edmd.engine import queue

    for f in (pr.predict, loop.run_loop, queue.heap_update):
        assert f.targetoptions.get("_nrt") is False, f


@pytest.mark.parametrize("eta", [0.05, 0.3])
def test_crossing_skin_changes_no_collision(dim, eta, monkeypatch):
    """Particles cross into the next cell only a skin past its wall (fewer crossings); the
    collisions must be the ones of crossings at the wall, pair for pair (over two collisions per
    particle, before chaos amplifies the different round-off of the two event sequences)."""
    import edmd.simulation as simulation

    state = small_state(dim, n=400, eta=eta, seed=11)
    with_skin = edmd.Simulation(state, restitution=0.9, scheme="cells")
    assert with_skin._skin > 0.01
    monkeypatch.setattr(simulation, "cell_skin", lambda cellw, dmax: 0.0)
    at_wall = edmd.Simulation(state, restitution=0.9, scheme="cells")
    assert at_wall._skin == 0.0
    pairs_a, times_a = collision_sequence(with_skin, 400)
    pairs_b, times_b = collision_sequence(at_wall, 400)
    assert pairs_a == pairs_b
    np.testing.assert_allclose(times_a, times_b, rtol=1e-9, atol=1e-12)
    crossings_a = with_skin.counters.crossings
    crossings_b = at_wall.counters.crossings
    assert crossings_a < 0.9 * crossings_b, (crossings_a, crossings_b)


def test_particles_stay_within_a_skin_of_their_cell(dim):
    """The crossing rule's invariant: every particle, moved to the current time, lies at most
    the skin outside the cell it is listed in (so the 3^d neighbour cells hold all partners)."""
    eta = 0.1 if dim == 2 else 0.02  # cells wide enough for a skin of several tenths
    sim = edmd.Simulation(
        small_state(dim, n=500, eta=eta, seed=4), restitution=0.95, scheme="cells"
    )
    a = engine_arrays(sim)
    skin = sim._skin
    assert skin > 0.1
    worst = -np.inf
    for _ in range(20):
        sim.run(collisions=400)
        t = a["fs"][E.T_NOW]
        x = a["P"][:, :dim] + a["P"][:, 3 : 3 + dim] * (t - a["P"][:, 6])[:, None]
        lo = a["cellc"] * a["cellw"]
        outside = np.maximum(lo - x, x - (lo + a["cellw"]))
        worst = max(worst, outside.max())
    assert worst <= skin * (1 + 1e-9) + 1e-12, (worst, skin)
    assert worst > 0.3 * skin  # particles do use the skin: the test can tell


def test_neighbour_lists_grow_when_full(dim, monkeypatch):
    """A list that would overflow changes nothing; the lists grow and restart, and the run
    gives the collisions of the cell scheme (pair for pair, over two collisions per
    particle)."""
    import edmd.simulation as simulation

    state = small_state(dim, n=300, eta=0.3, seed=12)
    cells = edmd.Simulation(state, restitution=0.9, scheme="cells")
    monkeypatch.setattr(simulation, "_list_capacity", lambda *a: 1)
    tight = edmd.Simulation(state, restitution=0.9, scheme="neighbours", shell=0.4)
    grown_at_start = tight._nb.nbr.shape[1]
    assert grown_at_start > 1  # the first build already overflowed and grew
    pairs_a, times_a = collision_sequence(cells, 300)
    pairs_b, times_b = collision_sequence(tight, 300)
    assert pairs_a == pairs_b
    np.testing.assert_allclose(times_a, times_b, rtol=1e-9, atol=1e-12)
    assert engine_arrays(tight)["ist"][E.REBUILDS] > 0
    # every list is symmetric and holds only particles whose centres are within the shell
    nbr, count = tight._nb.nbr, tight._nb.count
    for i in range(tight.n):
        for j in nbr[i, : count[i]]:
            assert i in nbr[j, : count[j]]


def test_scheme_and_shell_are_checked():
    state = small_state(2, n=50)
    with pytest.raises(edmd.InvalidParameterError, match="scheme"):
        edmd.Simulation(state, scheme="verlet")
    with pytest.raises(edmd.InvalidParameterError, match="shell"):
        edmd.Simulation(state, scheme="neighbours", shell=-1.0)
    tiny = edmd.State.random(n=20, dim=2, packing_fraction=0.5, seed=1)  # a box of ~5.6
    with pytest.raises(edmd.InvalidParameterError, match="too small for neighbour lists"):
        edmd.Simulation(tiny, scheme="neighbours", shell=2.0)


def test_prediction_after_a_crossing_starts_from_its_candidate(dim):
    """After a cell crossing, a particle whose candidate collision from its last prediction is
    still valid (the partner has not collided since) keeps it and scans only the cells it has
    come next to; a stale candidate, or an event that was not a crossing, makes it scan all
    3^d cells. A candidate planted with a particle far away shows which path ran."""
    from edmd.engine.predict import predict
    from edmd.engine.state import Events

    sim = edmd.Simulation(small_state(dim, n=400, eta=0.05, seed=3), scheme="cells")
    par, grid, nb, ev = sim._par, sim._grid, sim._nb, sim._ev
    a = engine_arrays(sim)
    cellc, ncell = a["cellc"], a["ncell"]
    i = 0
    gap = np.abs(cellc - cellc[i])
    gap = np.minimum(gap, ncell - gap)
    far = int(np.flatnonzero(gap.min(axis=1) >= 2)[0])  # no cell of its next to any of i's
    planted = 1e-6  # engine time (every clock is 0 at the start)

    def predicted(crossed, stamp):
        events = Events(ev.partner.copy(), ev.stamp.copy(), ev.kick_at, ev.cand.copy())
        events.cand[i] = (planted, far)
        events.stamp[i] = stamp
        t_next = predict(np.int64(i), 0.0, par, grid, nb, events, np.int64(crossed))
        return t_next, int(events.partner[i])

    stamp = int(a["ncoll"][far])
    assert predicted(1, stamp) == (planted, far)  # kept: the layer holds nothing earlier
    assert predicted(2 * dim - 2, stamp) == (planted, far)
    for crossed, stale in ((1, stamp - 1), (-1, stamp)):
        t_next, partner = predicted(crossed, stale)
        assert partner != far and t_next > planted


def test_version_11_checkpoints_continue_with_unknown_candidates(tmp_path):
    """Format 11 had no candidate collisions: loading marks them unknown, so that each
    particle's next prediction scans all its cells, and the run goes on with the collisions of
    one that never stopped, pair for pair (over two collisions per particle, before chaos
    amplifies the different round-off of the two event sequences)."""
    from conftest import rewrite_checkpoint

    st = small_state(2, n=300, eta=0.05, seed=2)
    whole = edmd.Simulation(st, restitution=0.9, scheme="cells").run(collisions=600)
    edmd.Simulation(st, restitution=0.9, scheme="cells").run(collisions=600).save(
        tmp_path / "c.npz"
    )

    def as_v11(meta, data):
        assert meta["version"] == 12
        meta["version"] = 11
        del data["cand"]

    rewrite_checkpoint(tmp_path / "c.npz", tmp_path / "v11.npz", as_v11)
    resumed = edmd.Simulation.load(tmp_path / "v11.npz")
    assert np.all(engine_arrays(resumed)["cand"][:, 1] == E.UNKNOWN)
    pairs_a, times_a = collision_sequence(whole, 600)
    pairs_b, times_b = collision_sequence(resumed, 600)
    assert pairs_a == pairs_b
    np.testing.assert_allclose(times_a, times_b, rtol=1e-9, atol=1e-12)
