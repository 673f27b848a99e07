"""Observers: exact trigger instants, no perturbation, thermo read-outs, samplers, export."""

import csv
import hashlib
import itertools
import math

import numpy as np
import pytest

import edmd
from edmd.errors import InvalidParameterError
from edmd.io import thermo
from edmd.moments import kinetic_temperature, sonine_a2
from edmd.observe import (
    At,
    Every,
    KineticLog,
    LogSpaced,
    Observer,
    PositionSampler,
    SubBoxCounter,
    ThermoLog,
    VelocitySampler,
    VirialLog,
    per_particle_to_collisions,
    run_observed,
)

from conftest import same_arrays, small_state


class Probe(Observer):
    """Records reference values straight from the simulation's public read-outs."""

    def __init__(self, trigger):
        super().__init__(trigger)
        self.rows = []

    def record(self, sim):
        st = sim.state
        self.rows.append((st.temperature, st.kinetic_energy, *st.momentum, sim.dissipated_energy))


# ------------------------------------------------------------------------------ triggers
def test_per_particle_to_collisions():
    assert per_particle_to_collisions(0.3, 200) == 30  # 0.3 * 200 / 2 = 30.000000000000004
    assert per_particle_to_collisions(3 * 0.1, 200) == 30
    assert per_particle_to_collisions(1.0, 201) == 101
    assert per_particle_to_collisions(0.0, 201) == 0
    assert per_particle_to_collisions(0.001, 200) == 1


@pytest.mark.parametrize("n", [200, 201])
def test_every_per_particle_fires_at_exact_collision_counts(n):
    sim = edmd.Simulation(small_state(2, n=n, seed=1), restitution=0.9)
    obs = Probe(Every(per_particle=0.7))
    sim.attach(obs).run(collisions=2000)
    expect = [math.ceil(round(k * 0.7 * n / 2, 9)) for k in range(100)]
    expect = [c for c in expect if c <= 2000]
    assert obs.collision_counts.tolist() == expect
    assert obs.collision_counts[0] == 0  # the initial state is the first sample


def test_every_collisions_with_start_and_across_runs():
    sim = edmd.Simulation(small_state(3, seed=2))
    obs = Probe(Every(collisions=300, start=100))
    sim.attach(obs)
    sim.run(collisions=700)
    sim.run(collisions=1000)  # a second run continues the schedule
    assert obs.collision_counts.tolist() == list(range(100, 1701, 300))


def test_every_time_lands_exactly():
    sim = edmd.Simulation(small_state(2, seed=3), restitution=0.8)
    obs = Probe(Every(time=0.05))
    sim.attach(obs).run(time=1.0)
    # instants are start + k * interval, computed by multiplication: exact equality
    assert obs.times.tolist() == [k * 0.05 for k in range(len(obs))]
    assert len(obs) >= 20 and obs.times[-1] <= 1.0


def test_every_attached_late_skips_passed_instants():
    sim = edmd.Simulation(small_state(2, seed=3))
    sim.run(collisions=1234)
    obs = Probe(Every(collisions=500, start=0))
    sim.attach(obs).run(collisions=1000)
    assert obs.collision_counts.tolist() == [1500, 2000]


def test_log_spaced_time_and_per_particle_and_collisions():
    sim = edmd.Simulation(small_state(2, seed=4))
    n = sim.n
    by_t = Probe(LogSpaced(0.01, 2.0, 9, unit="time"))
    by_c = Probe(LogSpaced(0.1, 10.0, 11, unit="per_particle"))
    by_k = Probe(LogSpaced(1, 1000, 13, unit="collisions"))
    sim.attach(by_t).attach(by_c).attach(by_k)
    sim.run(time=12.0)
    assert sim.collisions_per_particle > 10
    t_expect = np.geomspace(0.01, 2.0, 9)
    t_expect[0], t_expect[-1] = 0.01, 2.0
    assert by_t.times.tolist() == t_expect.tolist()
    c_expect = sorted({per_particle_to_collisions(c, n) for c in np.geomspace(0.1, 10.0, 11)})
    assert by_c.collision_counts.tolist() == c_expect
    assert by_c.collision_counts[-1] == 10 * n // 2
    k_expect = np.unique(np.rint(np.geomspace(1, 1000, 13)).astype(int)).tolist()
    assert by_k.collision_counts.tolist() == k_expect
    # exhausted triggers ask for nothing more
    assert by_t.next_trigger(sim) == (None, None)


def test_log_spaced_origin():
    sim = edmd.Simulation(small_state(2, seed=4))
    sim.run(time=0.5)
    obs = Probe(LogSpaced(0.1, 0.4, 3, unit="time", origin=sim.time))
    sim.attach(obs).run(time=1.0)
    np.testing.assert_allclose(obs.times, 0.5 + np.array([0.1, 0.2, 0.4]), rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    "kwargs", [{}, {"collisions": 10, "time": 1.0}, {"per_particle": 1, "collisions": 3}]
)
def test_exactly_one_unit(kwargs):
    with pytest.raises(InvalidParameterError, match="exactly one"):
        Every(**kwargs)


def test_bad_trigger_parameters():
    for bad in (
        dict(collisions=0),
        dict(collisions=1.5),
        dict(time=-1.0),
        dict(time=math.inf),
        dict(per_particle=0),
        dict(collisions=5, start=-1),
    ):
        with pytest.raises(InvalidParameterError):
            Every(**bad)
    with pytest.raises(InvalidParameterError):
        LogSpaced(1, 10, 5, unit="seconds")
    with pytest.raises(InvalidParameterError):
        LogSpaced(0, 10, 5)
    with pytest.raises(InvalidParameterError):
        LogSpaced(10, 1, 5)
    with pytest.raises(InvalidParameterError):
        ThermoLog("every second")
    shared = Every(time=1.0)
    ThermoLog(shared)
    with pytest.raises(InvalidParameterError, match="another observer"):
        VelocitySampler(shared)


# ------------------------------------------------------------------------------ no perturbation
def test_observers_do_not_change_the_trajectory(dim):
    state = small_state(dim, seed=5)
    plain = edmd.Simulation(state, restitution=0.9).run(collisions=6000)
    watched = edmd.Simulation(state, restitution=0.9)
    observers = [
        ThermoLog(Every(time=0.03)),
        VelocitySampler(Every(per_particle=0.3)),
        PositionSampler(LogSpaced(1e-3, 5.0, 25)),
        Probe(Every(collisions=777)),
        SubBoxCounter(Every(per_particle=1.1), sides=[2.0, 4.0]),
    ]
    for obs in observers:
        watched.attach(obs)
    watched.run(collisions=6000)
    assert all(len(obs) > 5 for obs in observers)
    # every engine array, the scalars (times, virial, dissipated energy) included
    assert same_arrays(plain, watched)
    assert plain.time == watched.time


# ------------------------------------------------------------------------------ ThermoLog
def test_thermolog_matches_state_readouts(dim):
    state = small_state(dim, seed=6)
    sim = edmd.Simulation(state, restitution=0.85)
    log, probe = ThermoLog(Every(per_particle=0.5)), Probe(Every(per_particle=0.5))
    sim.attach(log).attach(probe).run(collisions=3000)
    rec = log.to_records()
    ref = np.array(probe.rows)
    assert len(rec) == len(ref) > 5
    assert np.array_equal(rec["temperature"], ref[:, 0])  # bit-identical to sim.state.temperature
    np.testing.assert_allclose(rec["kinetic_energy"], ref[:, 1], rtol=1e-14)
    for k, c in enumerate("xyz"[:dim]):
        np.testing.assert_allclose(rec[f"momentum_{c}"], ref[:, 2 + k], rtol=0, atol=1e-12)
    assert np.array_equal(rec["dissipated_energy"], ref[:, -1])
    assert np.array_equal(rec["collisions_per_particle"], 2 * rec["collisions"] / sim.n)
    np.testing.assert_allclose(rec["temperature_0"], rec["temperature"], rtol=1e-12)
    # the interval columns start with NaN, then are finite; the rate is 2 ΔC / (N Δt)
    for col in ("pressure", "compressibility", "collision_rate"):
        assert math.isnan(rec[col][0]) and np.all(np.isfinite(rec[col][1:]))
    rate = 2 * np.diff(rec["collisions"]) / (sim.n * np.diff(rec["time"]))
    np.testing.assert_allclose(rec["collision_rate"][1:], rate, rtol=1e-12)
    assert log["a2"].shape == (len(rec),)
    assert log.columns == list(rec.dtype.names)


def test_thermolog_species_temperatures():
    rng = np.random.default_rng(0)
    n = 200
    big = rng.random(n) < 0.3
    diameters = np.where(big, 1.4, 1.0)
    masses = np.where(big, 2.0, 1.0)
    state = edmd.State.random(
        n=n, dim=2, packing_fraction=0.2, diameters=diameters, masses=masses, seed=7
    )
    sim = edmd.Simulation(state, restitution=0.9)
    log = ThermoLog(Every(per_particle=1.0))
    sim.attach(log).run(collisions=1000)
    assert [(s["diameter"], s["mass"], s["count"]) for s in log.species] == [
        (1.0, 1.0, int((~big).sum())),
        (1.4, 2.0, int(big.sum())),
    ]
    rec = log.to_records()
    counts = [s["count"] for s in log.species]
    mix = (counts[0] * rec["temperature_0"] + counts[1] * rec["temperature_1"]) / n
    np.testing.assert_allclose(mix, rec["temperature"], rtol=1e-12)
    # direct check of the last row
    st = sim.state
    u = st.velocities - st.momentum / st.masses.sum()
    t_big = np.sum(st.masses[big, None] * u[big] ** 2) / (2 * big.sum())
    assert rec["temperature_1"][-1] == pytest.approx(t_big, rel=1e-12)


def _rough_mixture(dim, n=160, seed=3):
    """A cooling binary mixture of rough particles: 30 % large and heavy, spinning."""
    big = np.random.default_rng(seed).random(n) < 0.3
    state = edmd.State.random(
        n=n,
        dim=dim,
        packing_fraction=0.15,
        diameters=np.where(big, 1.4, 1.0),
        masses=np.where(big, 2.0, 1.0),
        seed=seed,
        spin_temperature=0.7,
    )
    return edmd.Simulation(state, 0.9, roughness=edmd.ConstantRoughness(0.3)), big


def _direct_rotational_temperature(sim, chosen) -> float:
    """Σ_{i∈chosen} I ω² / (f N_chosen), straight from the simulation's read-outs."""
    w = sim.angular_velocities[chosen]
    return float(np.sum(sim.moments_of_inertia[chosen] * np.sum(w * w, axis=1))) / (
        w.shape[1] * w.shape[0]
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_thermolog_rotational_temperatures_per_species(dim):
    sim, big = _rough_mixture(dim)
    n = big.size
    log = ThermoLog(Every(per_particle=1.0))
    sim.attach(log).run(collisions=4 * n)
    # the per-species columns end the table, after every column a table without them has
    assert log.columns == thermo.columns(2, dim, rough=True)
    assert log.columns[-3:] == ["a2_rotational", "T_rotational_0", "T_rotational_1"]
    q = sim.roughness.shape_factor(dim)
    assert [(s["diameter"], s["mass"], s["count"]) for s in log.species] == [
        (1.0, 1.0, int((~big).sum())),
        (1.4, 2.0, int(big.sum())),
    ]
    for s, d, m in zip(log.species, (1.0, 1.4), (1.0, 2.0)):
        assert s["inertia"] == pytest.approx(q * m * (d / 2) ** 2, rel=1e-15)
    rec = log.to_records()
    assert len(rec) >= 4
    # the last row against NumPy on the read-outs at that instant
    assert rec["T_rotational_0"][-1] == pytest.approx(
        _direct_rotational_temperature(sim, ~big), rel=1e-12
    )
    assert rec["T_rotational_1"][-1] == pytest.approx(
        _direct_rotational_temperature(sim, big), rel=1e-12
    )
    # the N_s-weighted mean of the species' T_rot is the mixture's, on every row
    counts = [s["count"] for s in log.species]
    mix = (counts[0] * rec["T_rotational_0"] + counts[1] * rec["T_rotational_1"]) / n
    np.testing.assert_allclose(mix, rec["T_rotational"], rtol=1e-12)
    # the species cool at their own rates: the columns are not copies of one another
    assert not np.allclose(rec["T_rotational_0"][1:], rec["T_rotational_1"][1:], rtol=1e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_thermolog_one_rough_species_has_one_rotational_column_equal_to_the_mixtures(dim):
    state = small_state(dim, n=120, eta=0.1, seed=2, spin_temperature=0.5)
    sim = edmd.Simulation(state, 0.9, roughness=edmd.ConstantRoughness(0.5))
    log = ThermoLog(Every(per_particle=1.0))
    sim.attach(log).run(collisions=3 * 120)
    assert [c for c in log.columns if c.startswith("T_rotational_")] == ["T_rotational_0"]
    rec = log.to_records()
    np.testing.assert_array_equal(rec["T_rotational_0"], rec["T_rotational"])
    assert rec["T_rotational_0"][-1] == pytest.approx(
        _direct_rotational_temperature(sim, np.ones(120, bool)), rel=1e-12
    )


class _TwoShapes(edmd.Simulation):
    """A simulation whose ThermoLog sees two shape factors q among equal particles (half of
    them hollow, q twice the model's): the collisions use the model's one q, but the species
    key and the rotational temperatures of the log take the moments of inertia it reads."""

    @property
    def moments_of_inertia(self):
        inertia = super().moments_of_inertia
        inertia[1::2] *= 2.0
        return inertia


def test_thermolog_tells_equal_particles_of_different_inertia_apart():
    n = 100
    state = small_state(2, n=n, eta=0.1, seed=8, spin_temperature=0.5)
    sim = _TwoShapes(state, 0.9, roughness=edmd.ConstantRoughness(0.2))
    log = ThermoLog(Every(per_particle=1.0))
    sim.attach(log).run(collisions=2 * n)
    q = sim.roughness.shape_factor(2)
    assert [(s["diameter"], s["mass"], s["inertia"], s["count"]) for s in log.species] == [
        (1.0, 1.0, q / 4, n // 2),
        (1.0, 1.0, q / 2, n // 2),
    ]
    assert log.columns == thermo.columns(2, 2, rough=True)
    rec = log.to_records()
    solid = np.arange(n) % 2 == 0
    assert rec["T_rotational_0"][-1] == pytest.approx(
        _direct_rotational_temperature(sim, solid), rel=1e-12
    )
    assert rec["T_rotational_1"][-1] == pytest.approx(
        _direct_rotational_temperature(sim, ~solid), rel=1e-12
    )
    # the translational temperatures split along the same species
    mix = (rec["temperature_0"] + rec["temperature_1"]) / 2
    np.testing.assert_allclose(mix, rec["temperature"], rtol=1e-12)


#: SHA-256 of the thermo CSV of :func:`_smooth_mixture_csv`, taken before the rotational
#: temperatures per species were added: a smooth run's table must stay bit for bit what it was
#: (a deliberate change of the engine's trajectories or of the CSV format changes it too; the
#: last one: the prediction after a crossing starts from its candidate, whose time differs
#: from a fresh scan's by round-off)
SMOOTH_THERMO_CSV_SHA256 = {
    2: "75a70ae0b89b99998a3a7b2bf08e82765118c701bd11c526c3f570252f98aec7",
    3: "3a49a5f23131e3ee2197913946ff373c8bfaff249b7a2ff56f1e14d8f98e48ed",
}


def _smooth_mixture_csv(dim, path) -> bytes:
    n = 80
    big = np.random.default_rng(5).random(n) < 0.4
    state = edmd.State.random(
        n=n,
        dim=dim,
        packing_fraction=0.15,
        diameters=np.where(big, 1.3, 1.0),
        masses=np.where(big, 1.8, 1.0),
        seed=6,
    )
    log = ThermoLog(Every(per_particle=1.0))
    edmd.Simulation(state, restitution=0.9).attach(log).run(collisions=10 * n)
    log.to_csv(path)
    return path.read_bytes()


@pytest.mark.parametrize("dim", [2, 3])
def test_a_smooth_mixtures_thermo_csv_is_unchanged(dim, tmp_path):
    text = _smooth_mixture_csv(dim, tmp_path / "thermo.csv")
    assert text.startswith(b",".join(c.encode() for c in thermo.columns(2, dim)) + b"\r\n")
    assert b"T_rot" not in text and b"inertia" not in text
    assert hashlib.sha256(text).hexdigest() == SMOOTH_THERMO_CSV_SHA256[dim]


def test_thermolog_pressure_sanity_henderson():
    # 2D, η = 0.3: Henderson Z = 2.0638; a loose check only (precise EOS tests live elsewhere)
    state = edmd.State.random(n=400, dim=2, packing_fraction=0.3, seed=8)
    sim = edmd.Simulation(state).run(collisions=20 * 200)
    log = ThermoLog(Every(per_particle=20.0))
    sim.attach(log).run(collisions=100 * 200)
    rec = log.to_records()
    assert len(rec) == 6
    z = rec["compressibility"][1:].mean()
    assert z == pytest.approx(2.0638, rel=0.10)
    np.testing.assert_allclose(
        rec["pressure"][1:] * state.volume,
        rec["compressibility"][1:] * state.n * rec["temperature"][1:],
        rtol=1e-10,
    )  # elastic: T constant, so T̄ = T
    # virial–rate identity Z − 1 = (√π σ / (2d)) √(m/T) ω, loosely
    omega = rec["collision_rate"][1:].mean()
    t = rec["temperature"][0]
    assert z - 1 == pytest.approx(math.sqrt(math.pi) / 4 * omega / math.sqrt(t), rel=0.10)


@pytest.mark.parametrize("rescale_every", [None, 700])
def test_dissipated_energy_column(rescale_every):
    state = small_state(2, seed=9)
    e0 = state.kinetic_energy
    sim = edmd.Simulation(state, restitution=0.8, rescale_every=rescale_every)
    log = ThermoLog(Every(per_particle=0.5))
    sim.attach(log).run(collisions=2000)
    rec = log.to_records()
    assert rec["dissipated_energy"][0] == 0.0
    assert rec["kinetic_energy"][-1] < 0.5 * e0  # it really cooled
    np.testing.assert_allclose(
        rec["dissipated_energy"], e0 - rec["kinetic_energy"], rtol=0, atol=1e-10 * e0
    )
    assert np.all(np.diff(rec["dissipated_energy"]) > 0)


def test_thermolog_csv_round_trip(tmp_path):
    sim = edmd.Simulation(small_state(3, seed=10), restitution=0.9)
    log = ThermoLog(Every(time=0.1))
    sim.attach(log).run(time=1.0)
    rec = log.to_records()
    path = tmp_path / "thermo.csv"
    log.to_csv(path)
    back = ThermoLog.read_csv(path)
    assert back.dtype == rec.dtype
    for name in rec.dtype.names:
        assert np.array_equal(back[name], rec[name], equal_nan=name != "collisions")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == log.columns and len(rows) == len(rec) + 1
    # numpy reads it too, with the header as field names
    g = np.genfromtxt(path, delimiter=",", names=True)
    np.testing.assert_array_equal(g["temperature"], rec["temperature"])


def test_thermolog_to_pandas():
    sim = edmd.Simulation(small_state(2, seed=11))
    log = ThermoLog(Every(per_particle=1.0))
    sim.attach(log).run(collisions=300)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pandas"):
            log.to_pandas()
        return
    df = log.to_pandas()
    assert list(df.columns) == log.columns
    np.testing.assert_array_equal(df["temperature"].to_numpy(), log["temperature"])
    assert df.attrs["species"] == log.species


def test_empty_thermolog():
    log = ThermoLog(Every(time=1.0))
    assert log.columns == [] and len(log.to_records()) == 0


# ------------------------------------------------------------------------------ samplers
def test_velocity_sampler_all_and_chosen(dim):
    sim = edmd.Simulation(small_state(dim, seed=12), restitution=0.9)
    chosen = [3, 0, 17]
    mask = np.zeros(sim.n, bool)
    mask[[5, 9]] = True
    all_v = VelocitySampler(Every(per_particle=1.0))
    some = VelocitySampler(Every(per_particle=1.0), particles=chosen)
    masked = VelocitySampler(Every(per_particle=1.0), particles=mask)
    sim.attach(all_v).attach(some).attach(masked).run(collisions=sim.n * 3)
    v = all_v.velocities
    assert v.shape == (7, sim.n, dim) and v.dtype == np.float64
    assert np.array_equal(v[-1], sim.velocities)
    assert np.array_equal(some.velocities, v[:, chosen])
    assert np.array_equal(masked.velocities, v[:, [5, 9]])
    assert some.particles.tolist() == chosen
    assert np.array_equal(all_v.times, some.times)
    with pytest.raises(InvalidParameterError):
        bad = VelocitySampler(Every(time=1.0), particles=[sim.n])
        sim.attach(bad)
        try:
            sim.run(collisions=1)
        finally:
            sim.detach(bad)


def test_position_sampler(dim):
    sim = edmd.Simulation(small_state(dim, seed=13))
    full = PositionSampler(Every(time=0.2))
    half = PositionSampler(Every(time=0.2), dtype=np.float32)
    sim.attach(full).attach(half).run(time=1.0)
    st = sim.state
    assert full.positions.shape == (6, sim.n, dim) and half.positions.dtype == np.float32
    assert np.array_equal(full.positions[-1], st.positions)
    assert np.array_equal(full.images[-1], st.images)
    assert np.array_equal(full.unwrapped()[-1], st.unwrapped_positions)
    np.testing.assert_allclose(half.unwrapped(), full.unwrapped(), rtol=0, atol=1e-5 * st.box.max())
    assert np.all((full.positions >= 0) & (full.positions < st.box))


def _brute_force_count(positions, box, center, side):
    """Particles having a periodic image inside the open cube |x − center| < side/2."""
    dim = box.size
    count = 0
    for r in positions:
        for shift in itertools.product((-1, 0, 1), repeat=dim):
            image = r + np.array(shift) * box
            if np.all(np.abs(image - center) < side / 2):
                count += 1
                break
    return count


@pytest.mark.parametrize("center", [None, "corner"])
def test_sub_box_counter_agrees_with_brute_force(dim, center):
    sim = edmd.Simulation(small_state(dim, seed=14))
    box = sim.state.box
    c = None if center is None else np.full(dim, 0.3) + np.eye(dim)[0] * (box[0] - 1.0)
    sides = [1.5, 3.0, 0.6 * box.min(), box.min()]
    counter = SubBoxCounter(Every(per_particle=0.5), sides, center=c)
    positions = PositionSampler(Every(per_particle=0.5))
    sim.attach(counter).attach(positions).run(collisions=sim.n)
    counts = counter.counts
    assert counts.shape == (5, 4) and counts.dtype == np.int64
    centre = box / 2 if c is None else c
    for k, r in enumerate(positions.positions):
        for j, s in enumerate(sides):
            assert counts[k, j] == _brute_force_count(r, box, centre, s)
    assert np.all(counts[:, -1] <= sim.n) and np.all(np.diff(counts, axis=1) >= 0)
    np.testing.assert_allclose(counter.fractions, np.array(sides) ** dim / np.prod(box))


def test_sub_box_counter_rejects_bad_sides():
    with pytest.raises(InvalidParameterError):
        SubBoxCounter(Every(time=1.0), [-1.0])
    sim = edmd.Simulation(small_state(2, seed=15))
    too_big = SubBoxCounter(Every(time=1.0), [sim.state.box.min() * 1.5])
    sim.attach(too_big)
    with pytest.raises(InvalidParameterError, match="must not exceed"):
        sim.run(collisions=1)


# ------------------------------------------------------------------------------ At, logs, driver
def test_at_fires_at_the_given_instants_once_each():
    sim = edmd.Simulation(small_state(2, seed=21))
    obs = Probe(At([0, 7, 7, 150, 151, 900]))
    sim.attach(obs).run(collisions=1000)
    assert obs.collision_counts.tolist() == [0, 7, 150, 151, 900]  # 7 twice: sampled once
    late = Probe(At([0.5, 12.0], unit="per_particle"))  # c = 12 is C = 1200 for N = 200
    sim.attach(late).run(collisions=sim.n)  # c = 0.5 has passed when first asked: skipped
    assert late.collision_counts.tolist() == [1200]
    for bad in ([], [3, 1], [-1], [1.5], [[1, 2]], ["x"], [math.nan]):
        with pytest.raises(InvalidParameterError):
            At(bad)
    with pytest.raises(InvalidParameterError):
        At([1.0], unit="seconds")


@pytest.mark.parametrize("dim", [2, 3])
def test_kinetic_and_virial_logs_match_the_readouts(dim):
    sim = edmd.Simulation(small_state(dim, seed=22), restitution=0.9)
    kinetic, virial = KineticLog(Every(collisions=100)), VirialLog(Every(collisions=100))
    v, w = [], []

    class Readout(Observer):
        def record(self, sim):
            v.append(sim.velocities)
            w.append(sim.virial_sum)

    sim.attach(kinetic).attach(virial).attach(Readout(Every(collisions=100)))
    sim.run(collisions=500)
    masses = sim.state.masses
    assert len(kinetic) == len(virial) == 6
    assert kinetic.temperatures.tolist() == [kinetic_temperature(x, masses) for x in v]
    assert kinetic.a2.tolist() == [sonine_a2(x, masses) for x in v]
    assert virial.virial_sums.tolist() == w and w[0] == 0.0 and w[-1] > 0.0


def test_run_observed_attaches_runs_and_detaches():
    sim = edmd.Simulation(small_state(2, seed=23))
    kept = Probe(Every(collisions=50))
    sim.attach(kept)
    obs = Probe(At([0, 40, 100]))
    assert run_observed(sim, [obs], 100) is sim
    assert obs.collision_counts.tolist() == [0, 40, 100] and sim.observers == [kept]
    assert kept.collision_counts.tolist() == [0, 50, 100]
    start = Probe(At([100]))
    run_observed(sim, [start], 0)  # no run: the present instant is still sampled
    assert start.collision_counts.tolist() == [100] and sim.collisions == 100
