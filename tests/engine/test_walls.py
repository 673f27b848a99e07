"""Walls of the box (edmd.boundary, edmd.engine.walls): against the brute-force oracle, exact
energy and momentum books, the flux-weighted emission of thermal walls, the pressure on a wall,
checkpoints and the errors a user meets."""

import math

import numpy as np
import pytest

import edmd
from edmd import reference
from edmd.engine import walls as engine_walls
from edmd.errors import InvalidParameterError, InvalidStateError
from edmd.io import config as _config


def test_models_lower_to_the_engines_kind_codes():
    """The codes live in engine/wall_kinds.py alone; every model lowers to its own."""
    from edmd.engine import wall_kinds as K

    lowered = {
        edmd.Wall(): K.KIND_WALL,
        edmd.ThermalWall(1.0): K.KIND_THERMAL,
        edmd.SawtoothWall(1.0): K.KIND_SAWTOOTH,
        edmd.SinusoidalWall(0.1, 1.0): K.KIND_SINUSOIDAL,
    }
    for model, code in lowered.items():
        assert model.lower()[0] == code
    kind, _ = edmd.Boundaries(y=edmd.Wall()).lower(2)
    assert kind[0] == kind[1] == K.KIND_PERIODIC
    assert engine_walls.KIND_WALL == K.KIND_WALL  # the rules read the same module


def _hit_box(state, b):
    """Every centre at least its radius inside each wall (round-off aside)."""
    r = 0.5 * state.diameters
    for k in b.axes(state.dim):
        x = state.positions[:, k]
        assert np.all(x >= r - 1e-9) and np.all(x <= state.box[k] - r + 1e-9)


ORACLE_CASES = [
    (2, {"y": edmd.Wall()}, 0.2),
    (2, {"x": (edmd.Wall(0.7), edmd.SawtoothWall(0.5, 0.9)), "y": edmd.Wall()}, 0.3),
    (3, {"z": (edmd.SawtoothWall(1.0), edmd.Wall(0.9))}, 0.2),
    (3, {"x": edmd.Wall(), "y": edmd.Wall(), "z": edmd.Wall()}, 0.15),
]


@pytest.mark.parametrize("dim,spec,eta", ORACLE_CASES)
def test_walls_match_oracle(dim, spec, eta):
    """The engine and the brute-force integrator (which sees every pair and every wall at
    every step) give the same trajectory: the same wall hits, momentum and work per wall."""
    walls = "".join(spec)
    st = edmd.State.random(24 if dim == 2 else 40, dim, packing_fraction=eta, seed=11, walls=walls)
    sim = edmd.Simulation(st, 0.95, boundaries=spec).run(collisions=120)
    ref = reference.run(st, 0.95, collisions=120, boundaries=spec)
    assert sim.time == pytest.approx(ref.time, rel=1e-9)
    assert np.allclose(sim.state.positions, ref.state.positions, atol=1e-7)
    assert np.allclose(sim.state.velocities, ref.state.velocities, atol=1e-7)
    counts = np.zeros((dim, 2), np.int64)
    np.add.at(counts, (ref.wall_hits[:, 1], ref.wall_hits[:, 2]), 1)
    assert ref.wall_hits.shape[0] > 10  # the walls took part
    assert np.array_equal(sim.wall_hits, counts)
    assert np.allclose(sim.wall_impulse, ref.wall_impulse, atol=1e-8)
    assert np.allclose(sim.wall_work, ref.wall_work, atol=1e-8)
    _hit_box(sim.state, edmd.Boundaries(**spec))


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_walls_conserve_energy_and_tangential_momentum(dim):
    st = edmd.State.random(400, dim, packing_fraction=0.3, seed=2, walls="x")
    sim = edmd.Simulation(st, boundaries={"x": edmd.Wall()})
    e0, p0 = st.kinetic_energy, st.momentum
    sim.run(collisions=40_000)
    s = sim.state
    assert s.kinetic_energy == pytest.approx(e0, rel=1e-11)
    # walls on x take up x momentum only
    assert np.allclose(s.momentum[1:], p0[1:], atol=1e-9)
    assert sim.wall_hits.sum() > 1000
    assert np.all(sim.wall_hits[1:] == 0)
    _hit_box(s, sim.boundaries)


@pytest.mark.parametrize(
    "spec,eps",
    [
        ({"y": edmd.Wall(0.6)}, 1.0),
        ({"y": edmd.SawtoothWall(1.0, 0.8)}, 0.9),
        ({"y": (edmd.ThermalWall(3.0), edmd.ThermalWall(0.5))}, 0.95),
    ],
)
def test_energy_books_balance(spec, eps):
    """Kinetic energy now = at the start + what the walls put in − what collisions lost,
    to round-off, whatever the walls are."""
    st = edmd.State.random(300, 2, packing_fraction=0.1, seed=4, walls="y")
    sim = edmd.Simulation(st, eps, boundaries=spec, seed=9)
    sim.run(collisions=30_000)
    books = st.kinetic_energy + sim.wall_work.sum() - sim.dissipated_energy
    assert sim.state.kinetic_energy == pytest.approx(books, rel=1e-10)
    assert sim.wall_hits[1].sum() > 100


def _ideal_gas(walls_spec, n=60, time=6000.0, seed=1):
    """A nearly ideal gas (diameters a thousandth of the box) between walls, sampled in time:
    per-axis time averages of m v_k² with block-average errors."""
    box = np.array([10.0, 10.0])
    st = edmd.State.random(n, 2, box=box, diameters=0.01, seed=seed, walls="x")
    sim = edmd.Simulation(st, boundaries=walls_spec, seed=seed)
    sim.run(time=200.0)  # forget the start
    samples = []
    for _ in range(400):
        sim.run(time=time / 400)
        v = sim.velocities
        samples.append((v**2).mean(axis=0))
    samples = np.array(samples)
    blocks = samples.reshape(20, -1, 2).mean(axis=1)
    return samples.mean(axis=0), blocks.std(axis=0, ddof=1) / math.sqrt(blocks.shape[0]), sim


def test_thermal_walls_bring_a_gas_to_their_temperature():
    """Between two thermal walls at T_w, a gas is in equilibrium at T_w: the time average of
    m v_k² is T_w along the normal and the tangent. This holds only for the flux-weighted
    emission (a plain Maxwellian at the wall gives ⟨v_n²⟩ well below T_w, a gas cooled by
    the many slow particles it emits)."""
    tw = 2.0
    mean, err, _ = _ideal_gas({"x": edmd.ThermalWall(tw)})
    assert np.all(err < 0.05 * tw)
    assert np.all(np.abs(mean - tw) < 4 * err), (mean, err)


def test_ideal_gas_pressure_on_a_wall():
    """An elastic wall's pressure in a near-ideal gas is N T / (A (L − σ)): the momentum it
    takes up per time and area; lower and upper walls agree."""
    st = edmd.State.random(
        60, 2, box=[10.0, 10.0], diameters=0.01, seed=3, walls="x", temperature=1.5
    )
    sim = edmd.Simulation(st, boundaries={"x": edmd.Wall()})
    sim.run(time=100.0)
    blocks = []
    for _ in range(20):
        j0, t0 = sim.wall_impulse[0].copy(), sim.time
        sim.run(time=300.0)
        blocks.append((sim.wall_impulse[0] - j0) / ((sim.time - t0) * 10.0))
    blocks = np.array(blocks)
    mean = blocks.mean(axis=0)
    err = blocks.std(axis=0, ddof=1) / math.sqrt(blocks.shape[0])
    expected = 60 * 1.5 / (10.0 * (10.0 - 0.01))
    assert np.all(np.abs(mean - expected) < 4 * err), (mean, err, expected)
    assert np.all(err < 0.05 * expected)


def test_thermal_checkpoint_resumes_bit_identically(tmp_path):
    """The random stream is part of the checkpoint: a resumed thermal-wall run draws what the
    uninterrupted one draws."""
    st = edmd.State.random(200, 2, packing_fraction=0.2, seed=5, walls="y")
    spec = {"y": (edmd.ThermalWall(2.0), edmd.Wall(0.9))}
    whole = edmd.Simulation(st, 0.9, boundaries=spec, seed=7).run(collisions=6000)
    part = edmd.Simulation(st, 0.9, boundaries=spec, seed=7).run(collisions=2500)
    part.save(tmp_path / "c.npz")
    resumed = edmd.Simulation.load(tmp_path / "c.npz")
    assert resumed.boundaries == edmd.Boundaries(**spec)
    resumed.run(collisions=3500)
    assert np.array_equal(whole.state.positions, resumed.state.positions)
    assert np.array_equal(whole.state.velocities, resumed.state.velocities)
    assert np.array_equal(whole.wall_work, resumed.wall_work)
    other = edmd.Simulation(st, 0.9, boundaries=spec, seed=8).run(collisions=6000)
    assert not np.array_equal(whole.state.velocities, other.state.velocities)


def test_checkpoint_with_edited_boundaries_is_refused(tmp_path):
    import zipfile

    from conftest import rewrite_checkpoint

    st = edmd.State.random(100, 2, packing_fraction=0.2, seed=5, walls="y")
    sim = edmd.Simulation(st, boundaries={"y": edmd.Wall()}).run(collisions=500)
    sim.save(tmp_path / "c.npz")

    def edit(meta, data):
        meta["boundaries"] = {"y": [{"kind": "wall", "restitution": 0.5}] * 2}

    rewrite_checkpoint(tmp_path / "c.npz", tmp_path / "edited.npz", edit)
    with pytest.raises(edmd.CheckpointError, match="do not lower"):
        edmd.Simulation.load(tmp_path / "edited.npz")
    assert zipfile.is_zipfile(tmp_path / "c.npz")


def test_random_states_keep_clear_of_walls():
    for dim, walls, eta in [(2, "y", 0.5), (3, "xz", 0.3), (2, "xy", 0.05)]:
        st = edmd.State.random(500, dim, packing_fraction=eta, seed=1, walls=walls)
        _hit_box(st, edmd.Boundaries(**{a: edmd.Wall() for a in walls}))
        assert st.packing_fraction == pytest.approx(eta)


def test_errors_say_what_to_do():
    st = edmd.State.random(100, 2, packing_fraction=0.3, seed=1)
    with pytest.raises(InvalidStateError, match="walls='y'"):
        # a periodic placement puts some particle within a radius of y = 0 or L
        edmd.Simulation(
            edmd.State.random(400, 2, packing_fraction=0.5, seed=1), boundaries={"y": edmd.Wall()}
        )
    with pytest.raises(InvalidParameterError, match="cell scheme"):
        edmd.Simulation(
            edmd.State.random(100, 2, packing_fraction=0.3, seed=1, walls="x"),
            boundaries={"x": edmd.Wall()},
            scheme="neighbours",
        )
    with pytest.raises(InvalidParameterError, match="no z axis"):
        edmd.Simulation(st, boundaries={"z": edmd.Wall()})
    with pytest.raises(InvalidParameterError, match="unknown axes"):
        edmd.Simulation(st, boundaries={"w": edmd.Wall()})
    with pytest.raises(InvalidParameterError, match=r"\[0, 1\]"):
        edmd.Wall(1.5)
    with pytest.raises(InvalidParameterError, match="temperature"):
        edmd.ThermalWall(-1.0)
    with pytest.raises(InvalidParameterError, match="speed"):
        edmd.SawtoothWall(float("nan"))
    with pytest.raises(InvalidStateError, match="axes"):
        edmd.State.random(100, 2, packing_fraction=0.3, walls="z")
    with pytest.raises(InvalidStateError, match="too small for walls"):
        edmd.State.random(8, 2, box=[3.5, 10.0], walls="x")


def test_python_and_engine_rules_agree():
    """Each wall's reflect() (Python) and its lowered rule (compiled) give the same velocity."""
    rng = np.zeros(1, np.uint64)
    for wall in (edmd.Wall(), edmd.Wall(0.3), edmd.SawtoothWall(0.7, 0.5)):
        kind, params = wall.lower()
        for vn in (-0.1, -1.0, -3.7):
            assert engine_walls.reflect(kind, params, vn, 1.0, 1.0, rng) == pytest.approx(
                wall.reflect(vn)
            )


def test_boundaries_round_trip():
    b = edmd.Boundaries(x=(edmd.ThermalWall(2.0), edmd.SawtoothWall(0.5)), z=edmd.Wall(0.9))
    assert edmd.Boundaries.from_dict(b.to_dict()) == b
    assert b.axes(3) == (0, 2)
    assert not b.deterministic and not b.conservative
    assert "ThermalWall" in repr(b)


# ---------------------------------------------------------------- configs and run directories


@pytest.mark.parametrize(
    "table,message",
    [
        ('y = "walls"', "did you mean 'wall'"),
        ('y = { kind = "thermo", temperature = 1 }', 'did you mean "thermal"'),
        ('z = "wall"', "no z axis"),
        ('y = { kind = "wall", restitution = 2 }', "<= 1"),
        ('y = { kind = "sawtooth" }', "boundary.y.speed: required"),
        ('y = { lower = "wall", upper = 3 }', 'expected "wall" or a wall table'),
        ('y = { lower = "wall", uper = "wall" }', "did you mean 'upper'"),
    ],
)
def test_config_errors_name_the_key(table, message):
    with pytest.raises(_config.ConfigError, match=message):
        _config.parse_config(f"[system]\nn = 100\n[boundary]\n{table}\n")


def test_config_lowers_to_boundaries():
    cfg = _config.parse_config(
        '[system]\nn = 100\ndim = 3\n[boundary]\nx = "wall"\n'
        'z = { lower = { kind = "thermal", temperature = 2.0 }, '
        'upper = { kind = "sawtooth", speed = 0.5 } }\nseed = 4\n'
    )
    assert cfg.boundary.boundaries() == edmd.Boundaries(
        x=edmd.Wall(), z=(edmd.ThermalWall(2.0), edmd.SawtoothWall(0.5))
    )
    assert cfg.boundary.walled_axes() == "xz" and cfg.boundary.seed == 4
    assert _config.parse_config(_config.example_config()) == _config.Config()


def test_run_directory_with_walls_resumes_exactly(tmp_path):
    """A walled, driven run cut by a resume writes the thermo table (wall pressures and work
    included) an uninterrupted run writes."""
    from conftest import assert_resume_matches

    cfg = {
        "system": {"n": 300, "packing_fraction": 0.15, "seed": 2},
        "model": {"restitution": 0.9},
        "boundary": {
            "y": {
                "lower": {"kind": "thermal", "temperature": 1.5},
                "upper": {"kind": "wall", "restitution": 0.8},
            },
            "seed": 3,
        },
        "record": {"thermo_every": 1.0, "snapshot_every": 4.0},
    }
    a = assert_resume_matches(cfg, tmp_path, 12, 5)
    header = a.splitlines()[0].split(",")
    assert {"wall_pressure_y_lower", "wall_pressure_y_upper", "wall_work"} <= set(header)
    last = dict(zip(header, a.splitlines()[-1].split(",")))
    assert float(last["wall_pressure_y_lower"]) > 0 and float(last["wall_work"]) != 0


def test_analysis_of_a_walled_run(tmp_path):
    """A run between a hot and a cold wall gets density and temperature profiles (hotter at
    the hot wall) and a snapshot with its walls; Haff's law and g(r) are skipped, saying why."""
    from edmd.rundir import run as runner
    from edmd.rundir.analyze import analyze_directory

    cfg = {
        "system": {"n": 400, "packing_fraction": 0.1, "seed": 2},
        "boundary": {
            "y": {
                "lower": {"kind": "thermal", "temperature": 3.0},
                "upper": {"kind": "thermal", "temperature": 0.5},
            }
        },
        "run": {"collisions_per_particle": 40},
        "record": {"thermo_every": 2.0, "snapshot_every": 2.0},
    }
    d = str(tmp_path / "r")
    runner.run_directory(cfg, d, quiet=True)
    # the trajectory says where the walls are, for readers other than edmd
    from edmd.io.trajectory import read_walls

    walls = read_walls(f"{d}/trajectory.gsd")
    assert walls["boundaries"].axes(2) == (1,)
    assert np.isnan(walls["positions"][0]) and np.isfinite(walls["positions"][2])
    a = analyze_directory(d)
    p = a["profiles"]
    assert p["status"] == "ok" and p["axis"] == "y"
    assert p["temperature"][1] > 1.5 * p["temperature"][-2]
    assert a["cooling"]["status"] == "skipped" and a["structure"]["status"] == "skipped"
    assert "walls" in a["structure"]["reason"]
    assert a["maxwell_boltzmann"]["status"] == "skipped"
    # the energy books: the walls' work minus the dissipation is the change of the energy
    assert a["energy"]["status"] == "ok" and a["energy"]["books_max_relative"] < 1e-9
    assert {"profiles", "snapshot", "energy"} <= set(a["figures"])


@pytest.mark.parametrize("dim,eta", [(2, 0.3), (3, 0.2)])
def test_wall_pressure_is_the_bulk_equation_of_state(dim, eta):
    """Between elastic walls the momentum the walls take up per time and area is the bulk
    pressure n T Z(η) of the fluid in the middle of the box (Henderson in 2D, Carnahan–
    Starling in 3D; the walls' layering makes the bulk density differ from the mean, so it is
    measured). Measured: 2D η = 0.3 ratio 1.0005 ± 0.0093; 3D η = 0.2 1.0019 ± 0.0015."""
    from edmd.analysis import theory

    n = 2000
    side = (n * (math.pi / 4 if dim == 2 else math.pi / 6) / eta) ** (1 / dim)
    box = [2.0 * side] + [side / 2.0 ** (1 / (dim - 1))] * (dim - 1)  # long across the walls
    sim = edmd.Simulation(
        edmd.State.random(n, dim, box=box, seed=3, walls="x"), boundaries={"x": edmd.Wall()}
    )
    sim.run(collisions=20 * n)
    area = float(np.prod(box[1:]))
    pressures, densities = [], []
    for _ in range(20):
        j0, t0 = sim.wall_impulse[0].copy(), sim.time
        for _ in range(10):
            sim.run(time=2.0)
            middle = np.abs(sim.state.positions[:, 0] - box[0] / 2) < box[0] / 4
            densities.append(middle.sum() / (box[0] / 2 * area))
        pressures.append((sim.wall_impulse[0] - j0).mean() / ((sim.time - t0) * area))
    p, p_err = np.mean(pressures), np.std(pressures, ddof=1) / math.sqrt(len(pressures))
    bulk = float(np.mean(densities))
    eos = (
        bulk
        * sim.state.temperature
        * theory.compressibility_factor(theory.packing_fraction(bulk, 1.0, dim), dim)
    )
    assert abs(p - eos) < 4 * p_err + 0.005 * eos, (p, p_err, eos)
    assert p_err < 0.02 * eos
