"""Random kicks (edmd.WhiteNoise, edmd.engine.drive): exact momentum and energy books, the
heating rate of an elastic gas, the steady temperature of a heated granular gas against
kinetic theory, the shape (a2) of its steady state against homogeneous DSMC with the same
kicks and against the cooling state's, and exact resumes and re-sorts."""

import math

import numpy as np
import pytest

import edmd
from edmd import dsmc, moments
from edmd.analysis import theory
from edmd.analysis.eos import block_average
from edmd.errors import InvalidParameterError


def _driven(n=500, eta=0.1, eps=0.9, strength=0.5, rate=10.0, seed=2, **kw):
    st = edmd.State.random(n, 2, packing_fraction=eta, seed=seed)
    return st, edmd.Simulation(st, eps, driving=edmd.WhiteNoise(strength, rate), seed=seed, **kw)


def test_kicks_keep_momentum_and_balance_the_energy_books():
    st, sim = _driven()
    sim.run(collisions=20_000)
    s = sim.state
    assert np.allclose(s.momentum, st.momentum, atol=1e-10)
    assert sim.kicks > 10_000
    books = st.kinetic_energy + sim.kick_work - sim.dissipated_energy
    assert s.kinetic_energy == pytest.approx(books, rel=1e-10)


def test_an_elastic_gas_heats_at_the_noise_strength():
    """With nothing to cool it, dT/dt = m ξ0² exactly on average."""
    st, sim = _driven(n=2000, eps=1.0, strength=0.2, rate=5.0)
    sim.run(time=20.0)
    slope = (sim.state.temperature - st.temperature) / sim.time
    assert slope == pytest.approx(0.2, rel=0.03)


@pytest.mark.parametrize("eps", [0.9, 0.8])
def test_steady_temperature_matches_kinetic_theory(eps):
    """The heated steady state: m ξ0² = ζ(T) T with the Enskog cooling rate (VALIDATION.md §3).
    Measured at η = 0.05, N = 2000, 30 kicks per collision time: 1 % above the a2 = 0 theory
    at ε = 0.9 (velocity correlations lower the collision rate a little)."""
    _, sim = _driven(n=2000, eta=0.05, eps=eps, strength=0.5, rate=20.0, seed=3)
    sim.run(collisions=60_000)
    temps = []
    for _ in range(40):
        sim.run(collisions=4000)
        temps.append(sim.state.temperature)
    expected = theory.white_noise_temperature(0.5, eps, 0.05, dim=2)
    assert np.mean(temps) == pytest.approx(expected, rel=0.03)


def _steady_state_a2(dim, eps, seed, snapshots, n=2000, eta=0.05, strength=0.5, rate=20.0):
    """Mean a2 of the white-noise steady state, its standard error and the kicks per collision
    K = λ/ω measured: the per-snapshot coefficient (:func:`edmd.moments.sonine_a2`, no finite-N
    offset) of ``snapshots`` snapshots 2 collisions per particle apart, after 60 collisions per
    particle to settle from the start at T = 1 (T relaxes to its steady value within ~5
    collisions per particle); the SE from 20 blocks (neighbouring snapshots are correlated,
    lag-1 ≈ 0.2)."""
    st = edmd.State.random(n, dim, packing_fraction=eta, seed=seed)
    sim = edmd.Simulation(st, eps, driving=edmd.WhiteNoise(strength, rate), seed=seed)
    sim.run(collisions=30 * n)
    c0, t0 = sim.collisions, sim.time
    a2 = []
    for _ in range(snapshots):
        sim.run(collisions=n)  # c = 2C/N = 2 collisions per particle
        a2.append(moments.sonine_a2(sim.velocities))
    omega = 2 * (sim.collisions - c0) / (n * (sim.time - t0))
    return (*block_average(a2, 20), rate / omega)


@pytest.mark.slow
@pytest.mark.parametrize(("dim", "eta", "rate"), [(2, 0.01, 6.0), (3, 0.05, 20.0)])
def test_steady_state_a2_is_the_boltzmann_equations(dim, eta, rate):
    """The shape of the heated steady state (ε = 0.8, N = 2000, about 33 kicks per collision
    in 2D, 15 in 3D) against homogeneous DSMC of the Boltzmann equation with the same discrete
    kicks per collision (:mod:`edmd.dsmc`, 2 × 10⁴ particles): within ±0.003 plus 3 standard
    errors, as the cooling state's a2 is tested against DSMC; and more than 3σ from the cooling
    state's a2 (theory.sonine_a2_van_noije_ernst, theory.sonine_a2_dsmc). Measured: 2D
    η = 0.01 −0.0123 ± 0.0011 and −0.0121 ± 0.0009 (seeds 5, 6) against DSMC −0.0138 ± 0.0006;
    3D η = 0.05 −0.0050 ± 0.0010 (seed 5) and −0.0065 ± 0.0004 (2400 snapshots) against
    −0.0076 ± 0.0004. The engine sits 0.001–0.002 above DSMC in both (beyond 3σ in 2D): the
    density's velocity correlations, which the Boltzmann equation leaves out. At η = 0.002 (2D,
    the same kicks, N = 2000) the engine gives −0.0138 ± 0.0010 and −0.0157 ± 0.0007 (seeds 6,
    5), DSMC's values; the pair kicks' O(1/N) correlations are not it (in 3D N = 8000 gave
    −0.0059 ± 0.0005). The first-Sonine
    value with these kicks (theory.white_noise_a2, van Noije & Ernst's heated case) is −0.0124
    (2D) and −0.0074 (3D): the engine is within ±0.003 plus 3σ of it too."""
    a2, err, kicks = _steady_state_a2(dim, 0.8, seed=5, snapshots=600, eta=eta, rate=rate)
    assert err < 0.002
    run = dsmc.homogeneous(
        20000,
        dim,
        0.8,
        collisions_per_particle=300,
        driving=edmd.WhiteNoise(1.0, 1.0),
        kick_rate=dsmc.kick_rate(kicks, 1.0, 0.8, dim),
        seed=1,
    )
    boltzmann, boltzmann_err = block_average(run.after(30.0), 20)
    print(
        f"\nwhite noise {dim}D eta={eta}, {kicks:.1f} kicks per collision: a2 = {a2:.4f} ± "
        f"{err:.4f}, DSMC {boltzmann:.4f} ± {boltzmann_err:.4f}, first Sonine "
        f"{theory.white_noise_a2(0.8, dim, kicks):.4f}"
    )
    assert abs(a2 - boltzmann) < 0.003 + 3 * math.hypot(err, boltzmann_err)
    # and van Noije & Ernst's heated case (first Sonine, with these kicks), to the same ±0.003
    # that the first-Sonine approximation itself needs (DSMC lies 10–15 % beyond it)
    assert abs(a2 - theory.white_noise_a2(0.8, dim, kicks)) < 0.003 + 3 * err
    for hcs in (theory.sonine_a2_van_noije_ernst(0.8, dim), theory.sonine_a2_dsmc(0.8, dim)):
        assert abs(a2 - hcs) > 3 * err, (a2, err, hcs)


def test_driven_checkpoint_and_resort_change_nothing(tmp_path):
    """The kick clocks, the random stream and the partner draw (by user index) survive a
    checkpoint and the storage re-sort: the runs agree bit for bit."""
    _, whole = _driven(resort_every=0)
    whole.run(collisions=8000)
    _, part = _driven(resort_every=700)
    part.run(collisions=3000)
    part.save(tmp_path / "c.npz")
    resumed = edmd.Simulation.load(tmp_path / "c.npz")
    assert resumed.driving == edmd.WhiteNoise(0.5, 10.0)
    resumed.run(collisions=5000)
    assert np.array_equal(whole.state.positions, resumed.state.positions)
    assert np.array_equal(whole.state.velocities, resumed.state.velocities)
    assert whole.kick_work == resumed.kick_work and whole.kicks == resumed.kicks


def test_driving_with_walls():
    """Kicks and walls together: the books still balance."""
    st = edmd.State.random(300, 2, packing_fraction=0.1, seed=1, walls="y")
    sim = edmd.Simulation(
        st, 0.9, boundaries={"y": edmd.Wall(0.8)}, driving=edmd.WhiteNoise(0.3, 5.0), seed=4
    )
    sim.run(collisions=10_000)
    books = st.kinetic_energy + sim.kick_work + sim.wall_work.sum() - sim.dissipated_energy
    assert sim.state.kinetic_energy == pytest.approx(books, rel=1e-10)


def test_driving_errors():
    st = edmd.State.random(100, 2, packing_fraction=0.2, seed=1)
    noise = edmd.WhiteNoise(0.1, 1.0)
    with pytest.raises(InvalidParameterError, match="rescale_every"):
        edmd.Simulation(st, 0.9, driving=noise, rescale_every=1000)
    with pytest.raises(InvalidParameterError, match="cell scheme"):
        edmd.Simulation(st, 0.9, driving=noise, scheme="neighbours")
    with pytest.raises(InvalidParameterError, match="WhiteNoise"):
        edmd.Simulation(st, 0.9, driving=0.5)
    with pytest.raises(InvalidParameterError, match="strength"):
        edmd.WhiteNoise(-1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="rate"):
        edmd.WhiteNoise(1.0, float("inf"))


def test_driven_run_directory_resumes_exactly(tmp_path):
    from edmd.io import config as _config

    from conftest import assert_resume_matches

    with pytest.raises(_config.ConfigError, match='did you mean "white_noise"'):
        _config.parse_config('[model]\ndriving = { kind = "white", strength = 1, rate = 2 }\n')
    cfg = {
        "system": {"n": 300, "packing_fraction": 0.1, "seed": 2},
        "model": {
            "restitution": 0.9,
            "driving": {"kind": "white_noise", "strength": 0.5, "rate": 10.0},
        },
        "record": {"thermo_every": 1.0, "snapshot_every": 5.0},
    }
    table = assert_resume_matches(cfg, tmp_path, 10, 4)
    assert table.splitlines()[0].split(",")[-1] == "kick_work"
    # the energy books of the driven run: kicks in, collisions out, the difference kept
    from edmd.rundir.analyze import analyze_directory

    a = analyze_directory(str(tmp_path / "whole"), figures=False)
    assert a["energy"]["status"] == "ok" and a["energy"]["books_max_relative"] < 1e-9


# ---------------------------------------------------------------- the Andersen thermostat
def test_driving_codes_agree_with_engine():
    from edmd import driving
    from edmd.engine import drive

    assert driving.KIND_WHITE_NOISE == drive.KIND_WHITE_NOISE
    assert driving.KIND_ANDERSEN == drive.KIND_ANDERSEN


def test_andersen_brings_an_elastic_gas_to_the_bath():
    """From an equal-speed start at T = 1, a bath at T = 2 makes the gas Maxwellian at 2:
    the time-averaged T is 2 and a2 is 0 within their errors."""
    from edmd.analysis.thermalization import sonine_a2

    st = edmd.State.random(
        1000, 2, packing_fraction=0.1, seed=5, velocity_distribution="equal_speed"
    )
    sim = edmd.Simulation(st, driving=edmd.Andersen(2.0, 0.5), seed=5)
    sim.run(time=20.0)  # 10 redraws per particle
    temps, a2 = [], []
    for _ in range(60):
        sim.run(time=1.0)
        temps.append(sim.state.temperature)
        a2.append(sonine_a2(sim.velocities))
    t_err = np.std(temps, ddof=1) / np.sqrt(len(temps)) * 2  # samples ~2 apart in memory
    assert abs(np.mean(temps) - 2.0) < 4 * t_err + 0.01
    assert abs(np.mean(a2)) < 4 * np.std(a2, ddof=1) / np.sqrt(len(a2) / 2) + 0.005


def test_andersen_books_with_walls_and_gravity():
    """A bath, inelastic collisions, walls and gravity at once: kinetic + potential energy
    moves only by what the bath and the walls put in and the collisions lose."""
    st = edmd.State.random(300, 2, packing_fraction=0.1, seed=2, walls="y")
    sim = edmd.Simulation(
        st,
        edmd.TC(0.9, 1e-3),
        boundaries={"y": edmd.Wall(0.95)},
        gravity=(0.0, -0.2),
        driving=edmd.Andersen(2.0, 1.0),
        seed=3,
    )
    e0 = st.kinetic_energy + sim.potential_energy
    sim.run(collisions=20_000)
    books = e0 + sim.kick_work + sim.wall_work.sum() - sim.dissipated_energy
    assert sim.state.kinetic_energy + sim.potential_energy == pytest.approx(books, rel=1e-9)
    assert sim.kicks > 1000


def test_andersen_in_configs_and_checkpoints(tmp_path):
    from edmd.io import config as _config

    cfg = _config.parse_config(
        '[model]\ndriving = { kind = "andersen", temperature = 2.0, rate = 0.5 }\n'
    )
    assert cfg.model.driving_model() == edmd.Andersen(2.0, 0.5)
    with pytest.raises(_config.ConfigError, match="did you mean"):
        _config.parse_config(
            '[model]\ndriving = { kind = "andersn", temperature = 2.0, rate = 0.5 }\n'
        )
    st = edmd.State.random(200, 2, packing_fraction=0.2, seed=1)
    sim = edmd.Simulation(st, 0.9, driving=edmd.Andersen(1.0, 1.0)).run(collisions=3000)
    sim.save(tmp_path / "c.npz")
    back = edmd.Simulation.load(tmp_path / "c.npz")
    assert back.driving == edmd.Andersen(1.0, 1.0)
    back.run(collisions=2000)
    sim.run(collisions=2000)
    assert np.array_equal(back.state.velocities, sim.state.velocities)
