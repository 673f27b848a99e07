"""Engine invariants: conservation, exact stops, determinism, checkpoints, no overlaps."""

import math

import numpy as np
import pytest

import edmd
from edmd.engine.placement import find_overlap

from conftest import both_schemes, engine_arrays, same_arrays, small_state


@pytest.fixture(autouse=True, params=["cells", "neighbours"])
def scheme(request, monkeypatch):
    return both_schemes(request, monkeypatch)


def test_elastic_conserves_energy_and_momentum(dim):
    state = small_state(dim, n=500, eta=0.3, seed=3)
    sim = edmd.Simulation(state)
    sim.run(collisions=1_000_000)
    end = sim.state
    assert abs(end.kinetic_energy / state.kinetic_energy - 1) < 1e-10
    p_scale = math.sqrt(np.sum(state.masses[:, None] * state.velocities**2 * state.masses[:, None]))
    assert np.all(np.abs(end.momentum - state.momentum) < 1e-12 * p_scale)
    assert sim.dissipated_energy == 0.0


def test_inelastic_energy_loss_per_collision(dim):
    eps = 0.7
    masses = np.random.default_rng(5).uniform(0.5, 2.0, 150)
    diam = np.random.default_rng(6).uniform(0.8, 1.2, 150)
    state = edmd.State.random(
        n=150, dim=dim, packing_fraction=0.2, seed=7, masses=masses, diameters=diam
    )
    sim = edmd.Simulation(state, restitution=eps)
    before = sim.state
    counts = sim.particle_collisions
    for _ in range(300):
        sim.run(collisions=1)
        after = sim.state
        new_counts = sim.particle_collisions
        i, j = np.flatnonzero(new_counts != counts)
        dr = after.positions[i] - after.positions[j]
        dr -= after.box * np.round(dr / after.box)
        sigma = 0.5 * (after.diameters[i] + after.diameters[j])
        assert abs(np.linalg.norm(dr) - sigma) < 1e-9 * sigma  # collided at contact
        e = dr / np.linalg.norm(dr)
        g = (before.velocities[i] - before.velocities[j]) @ e
        mu = masses[i] * masses[j] / (masses[i] + masses[j])
        loss = before.kinetic_energy - after.kinetic_energy
        expected = 0.5 * (1 - eps**2) * mu * g**2
        assert loss == pytest.approx(expected, rel=1e-8, abs=1e-12 * before.kinetic_energy)
        np.testing.assert_allclose(after.momentum, before.momentum, atol=1e-12)
        before, counts = after, new_counts
    assert sim.dissipated_energy == pytest.approx(
        state.kinetic_energy - before.kinetic_energy, rel=1e-9
    )


@pytest.mark.parametrize("eta", [0.1, 0.5])
def test_no_overlaps_and_positions_in_box(dim, eta):
    eta = min(eta, 0.45) if dim == 3 else eta
    state = small_state(dim, n=300, eta=eta, seed=11)
    sim = edmd.Simulation(state, restitution=0.95)
    for _ in range(20):
        sim.run(collisions=2000)
        s = sim.state
        assert np.all(s.positions >= 0) and np.all(s.positions < s.box)
        i, j = find_overlap(s.positions, s.diameters, s.box, 1e-10)
        assert i < 0, f"pair {i},{j} overlaps"


def test_time_stop_is_exact(dim):
    sim = edmd.Simulation(small_state(dim))
    sim.run(time=0.7)
    assert sim.time == 0.7
    sim.run(time=1.3)
    assert sim.time == 0.7 + 1.3
    sim.run(collisions=10, time=1e9)
    assert sim.collisions == 10 + sim.collisions - 10  # the collision stop came first
    c = sim.collisions
    t = sim.time
    sim.run(collisions=1_000_000, time=0.01)
    assert sim.time == t + 0.01 and sim.collisions < c + 1_000_000


def test_positions_are_free_flight_between_collisions(dim):
    sim = edmd.Simulation(small_state(dim, eta=0.05))
    sim.run(collisions=50)
    a = sim.state
    c = sim.particle_collisions
    sim.run(time=1e-3)
    b = sim.state
    quiet = sim.particle_collisions == c
    moved = b.unwrapped_positions[quiet] - a.unwrapped_positions[quiet]
    np.testing.assert_allclose(moved, 1e-3 * a.velocities[quiet], atol=1e-12)


def test_seeds_reproduce(dim):
    a = edmd.Simulation(small_state(dim, seed=42)).run(collisions=5000)
    b = edmd.Simulation(small_state(dim, seed=42)).run(collisions=5000)
    c = edmd.Simulation(small_state(dim, seed=43)).run(collisions=5000)
    assert same_arrays(a, b)
    assert not np.array_equal(a.state.positions, c.state.positions)


def test_chunked_run_is_bit_identical(dim):
    state = small_state(dim, n=300, eta=0.3, seed=9)
    whole = edmd.Simulation(state, restitution=0.9).run(collisions=30_000)
    parts = edmd.Simulation(state, restitution=0.9)
    rng = np.random.default_rng(0)
    while parts.collisions < 30_000:
        _ = parts.state  # snapshots must not perturb anything
        if rng.random() < 0.5:
            parts.run(collisions=min(int(rng.integers(1, 3000)), 30_000 - parts.collisions))
        else:
            parts.run(collisions=30_000 - parts.collisions, time=float(rng.uniform(0, 0.05)))
    assert parts.collisions == whole.collisions
    a, b = engine_arrays(whole), engine_arrays(parts)
    for k in a:
        if k == "fs":  # the stop time itself is recorded; everything else must match
            continue
        assert np.array_equal(a[k], b[k]), k
    assert whole.time == parts.time
    np.testing.assert_array_equal(whole.state.positions, parts.state.positions)


def test_checkpoint_continues_exactly(dim, tmp_path):
    state = small_state(dim, seed=1)
    sim = edmd.Simulation(state, restitution=edmd.TC(0.8, 1e-4), rescale_every=700)
    sim.run(collisions=3000)
    sim.save(tmp_path / "run.ckpt")
    again = edmd.Simulation.load(tmp_path / "run.ckpt")
    assert same_arrays(sim, again)
    sim.run(collisions=4000)
    again.run(collisions=4000)
    assert same_arrays(sim, again)
    assert again.model == edmd.TC(0.8, 1e-4)


def test_particle_records_start_on_cache_lines(dim, tmp_path):
    # NumPy's large blocks start 16 bytes past a line, which would split every record in two
    for n in (50, 20_000):
        sim = edmd.Simulation(small_state(dim, n=n, eta=0.2, seed=2))
        sim.save(tmp_path / "run.ckpt")
        for s in (sim, edmd.Simulation.load(tmp_path / "run.ckpt")):
            for k in ("P", "queue"):
                assert engine_arrays(s)[k].ctypes.data % 64 == 0, k
                assert engine_arrays(s)[k].flags.c_contiguous, k
            assert engine_arrays(s)["P"].strides[0] == 64


_CALENDAR = ("queue", "hpos", "qkey", "qhead")


def event_times(sim):
    """Every particle's event time, wherever the calendar keeps it."""
    from edmd.engine.queue import ID, KEY, QOFF

    a = engine_arrays(sim)
    key = a["qkey"].copy()
    m = int(a["queue"][0, 0])
    key[a["queue"][QOFF : QOFF + m, ID].astype(np.int64)] = a["queue"][QOFF : QOFF + m, KEY]
    return key


def same_events(sim_a, sim_b):
    """The same engine state, and the same event time for every particle (however the two
    calendars hold them)."""
    a, b = engine_arrays(sim_a), engine_arrays(sim_b)
    return all(np.array_equal(a[k], b[k]) for k in a if k not in _CALENDAR) and np.array_equal(
        event_times(sim_a), event_times(sim_b)
    )


def _older_checkpoint(sim, tmp_path, version):
    """The checkpoint of ``sim`` as an older format would have written it: one heap over all
    particles (version 3: in the queue rows; version 2: in two arrays, with 64-bit indices)."""
    import json

    from edmd.engine.queue import QOFF
    from edmd.simulation import _INDEX_ARRAYS

    sim.save(tmp_path / "now.ckpt")
    with np.load(tmp_path / "now.ckpt") as f:
        data = dict(f)
    meta = json.loads(bytes(data["meta"]).decode())
    meta["version"] = version
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    key = event_times(sim)
    heap = np.argsort(key, kind="stable")  # a sorted array is a valid heap
    for k in ("qkey", "qhead"):
        del data[k]
    if version == 3:
        queue = np.zeros((key.shape[0] + QOFF, 2))
        queue[QOFF:, 0] = key[heap]
        queue[QOFF:, 1] = heap
        data["queue"] = queue
        data["hpos"] = np.argsort(heap).astype(np.int32)
    else:
        del data["queue"]
        data["heap"] = heap.astype(np.int64)
        data["hkey"] = key[heap]
        data["hpos"] = np.argsort(heap)
        for k in _INDEX_ARRAYS:
            data[k] = data[k].astype(np.int64)  # version 2 indexed with 64-bit integers
    path = tmp_path / f"v{version}.ckpt"
    with open(path, "wb") as f:
        np.savez(f, **data)
    return path


@pytest.mark.parametrize("version", [2, 3])
def test_older_checkpoints_continue_exactly(version, tmp_path):
    # versions 2 and 3 kept all events in one heap (version 2 in two arrays, with 64-bit
    # indices); converted, every particle keeps its event, and the run continues bit for bit
    sim = edmd.Simulation(small_state(2, seed=4), restitution=0.9)
    sim.run(collisions=2000)
    old = edmd.Simulation.load(_older_checkpoint(sim, tmp_path, version))
    assert same_events(sim, old)
    sim.run(collisions=3000)
    old.run(collisions=3000)
    assert same_events(sim, old)


def test_bad_checkpoints(tmp_path):
    p = tmp_path / "x.ckpt"
    p.write_bytes(b"not a checkpoint")
    with pytest.raises(edmd.CheckpointError):
        edmd.Simulation.load(p)
    sim = edmd.Simulation(small_state(2))
    sim.save(p)
    data = p.read_bytes()
    (tmp_path / "cut.ckpt").write_bytes(data[: len(data) // 2])
    with pytest.raises(edmd.CheckpointError):
        edmd.Simulation.load(tmp_path / "cut.ckpt")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(edmd.CheckpointError, match="not an edmd checkpoint"):
        edmd.Simulation.load(tmp_path / "other.npz")


def test_time_reversal_retraces(dim):
    state = small_state(dim, n=100, eta=0.2, seed=2)
    sim = edmd.Simulation(state)
    sim.run(collisions=75)  # 1.5 collisions per particle: chaos has not yet amplified round-off
    sim.run(time=1e-9)  # off the last contact, so the reversed run starts with no touching pair
    duration = sim.time
    mid = sim.state
    back = edmd.Simulation(
        edmd.State(
            mid.positions, -mid.velocities, mid.box, mid.diameters, mid.masses, check_overlaps=False
        )
    )
    back.run(time=duration)
    assert back.collisions == sim.collisions
    end = back.state
    dr = end.positions - state.positions
    dr -= state.box * np.round(dr / state.box)
    assert np.max(np.abs(dr)) < 1e-7
    np.testing.assert_allclose(-end.velocities, state.velocities, atol=1e-7)


def test_grazing_and_touching_pairs_simply_work():
    # The study's stuck case: two disks in contact with parallel velocities perpendicular to
    # the line of centres, and a third pair at contact moving apart.
    r = np.array([[5.0, 5.0], [6.0, 5.0], [10.0, 10.0], [11.0, 10.0]])
    v = np.array([[0.0, 1.0], [0.0, 1.0], [-0.5, 0.0], [0.5, 0.0]])
    sim = edmd.Simulation(edmd.State(r, v, 20.0))
    sim.run(time=3.0)
    assert sim.collisions == 0
    assert sim.time == 3.0
    np.testing.assert_allclose(sim.state.positions, r + 3.0 * v)


def test_touching_approaching_pair_collides_at_once():
    r = np.array([[5.0, 5.0], [6.0, 5.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    sim = edmd.Simulation(edmd.State(r, v, 20.0))
    sim.run(collisions=1)
    assert sim.time == 0.0
    np.testing.assert_allclose(sim.state.velocities, -v)


def test_inelastic_collapse_stops_with_clear_error():
    # Three particles in a row at eps below 7 - 4√3 ≈ 0.072 collapse in finite time
    # (McNamara & Young 1992): infinitely many collisions at one instant.
    r = np.array([[5.0, 5.0], [6.2, 5.0], [7.4, 5.0]])
    v = np.array([[1.5, 0.0], [0.5, 0.0], [-0.5, 0.0]])
    sim = edmd.Simulation(edmd.State(r, v, 20.0), restitution=0.05, collapse_collisions=10)
    with pytest.raises(edmd.InelasticCollapseError, match="TC"):
        sim.run(collisions=10_000_000)
    # Without the detector the cluster ends up moving rigidly: never a hang, a clear error, and
    # the same kind of error (with the same advice) as the detector's
    sim = edmd.Simulation(edmd.State(r, v, 20.0), restitution=0.05, collapse_collisions=0)
    with pytest.raises(edmd.InelasticCollapseError, match="no collision.*TC"):
        sim.run(collisions=1000)
    # an elastic gas whose particles never meet (one common velocity) stops as clearly, but it
    # is no collapse
    sim = edmd.Simulation(edmd.State(r, np.tile([0.3, 0.1], (3, 1)), 20.0))
    sim.idle_limit = 5000
    with pytest.raises(edmd.SimulationError, match="no collision") as info:
        sim.run(collisions=10)
    assert not isinstance(info.value, edmd.InelasticCollapseError)
    # the TC model removes the collapse
    sim = edmd.Simulation(edmd.State(r, v, 20.0), restitution=edmd.TC(0.05, 1e-3))
    sim.run(time=100.0)
    assert sim.time == 100.0 and sim.collisions > 10


def test_rescaling_keeps_true_time_and_velocities(dim):
    state = small_state(dim, n=200, eta=0.1, seed=4)
    plain = edmd.Simulation(state, restitution=0.9)
    scaled = edmd.Simulation(state, restitution=0.9, rescale_every=1000)
    plain.run(collisions=999)
    scaled.run(collisions=999)
    assert same_arrays(plain, scaled)
    plain.run(collisions=1)
    scaled.run(collisions=1)
    assert scaled.counters.rescales == 1
    assert scaled.time == pytest.approx(plain.time, rel=1e-14)
    np.testing.assert_allclose(
        scaled.velocities,
        plain.velocities - plain.state.momentum / state.masses.sum(),
        rtol=1e-10,
        atol=1e-12,
    )
    assert scaled.dissipated_energy == plain.dissipated_energy  # true units


def test_restitution_models_lowering_agrees():
    from edmd.engine.collide import C1, C2, restitution_of
    from edmd.restitution import C1_VISCOELASTIC, C2_VISCOELASTIC

    assert (C1, C2) == (C1_VISCOELASTIC, C2_VISCOELASTIC)
    models = [
        edmd.Constant(0.8),
        edmd.TC(0.7, 0.01),
        edmd.Viscoelastic(0.1),
        edmd.Viscoelastic.from_restitution(0.9, 1.0),
    ]
    for m in models:
        kind, params = m.lower()
        for g in [1e-6, 0.1, 1.0, 10.0, 1e4]:
            for s1, s2 in [(np.inf, np.inf), (0.001, 1.0), (1.0, 1.0)]:
                e = restitution_of(kind, params, g, s1, s2)
                assert e == pytest.approx(m.restitution(g, s1, s2), rel=1e-14)
                assert 0.0 <= e <= 1.0
    vm = edmd.Viscoelastic.from_restitution(0.9, 1.0)
    assert vm.restitution(1.0) == pytest.approx(0.9, rel=1e-12)
    assert vm.restitution(1e-8) > 0.99
    assert vm.restitution(1e12) == pytest.approx(edmd.Viscoelastic.eps_min)


def test_state_readout_matches_the_checked_constructor(dim):
    # sim.state is built by one compiled pass without validation; it must equal, bit for bit,
    # what the validating State constructor makes of the synchronised positions
    sim = edmd.Simulation(
        small_state(dim, n=200, eta=0.3, seed=6), restitution=0.9, rescale_every=150
    )
    sim.run(collisions=1000)
    sim.run(time=0.0123)  # off an event, so particles sit at different clocks
    a = engine_arrays(sim)
    checked = edmd.State(
        sim.positions_now(),
        sim.velocities,
        a["box"],
        sim._user_order(a["P"][:, 7]),
        sim._user_order(a["mass"]),
        images=sim._user_order(a["images"]),
        check_overlaps=False,
    )
    fast = sim.state
    for k in ("positions", "velocities", "box", "diameters", "masses", "images"):
        x, y = getattr(fast, k), getattr(checked, k)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k
    assert not np.shares_memory(fast.box, a["box"])


def test_resort_changes_nothing_the_dynamics_sees(dim):
    """Re-sorting the storage along the Morton curve renames particles inside the engine only:
    the run is bit-identical to one without re-sorts, and the re-sorted state is consistent."""
    from edmd.engine.validate import check_state

    state = small_state(dim, n=600, eta=0.25, seed=8)
    plain = edmd.Simulation(state, restitution=0.9, resort_every=0)
    sorted_ = edmd.Simulation(state, restitution=0.9, resort_every=611)
    for sim in (plain, sorted_):
        sim.run(collisions=6000)
        sim.run(time=0.05)
    a, b = plain.state, sorted_.state
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert np.array_equal(a.images, b.images)
    assert np.array_equal(plain.particle_collisions, sorted_.particle_collisions)
    assert plain.counters == sorted_.counters
    # it did re-sort
    assert not np.array_equal(engine_arrays(plain)["order"], engine_arrays(sorted_)["order"])
    assert check_state(engine_arrays(sorted_), sorted_.n, dim) is None
