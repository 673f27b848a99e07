"""Lees–Edwards boundaries (issue 16 step 3): the engine against the brute-force oracle, the
energy books of the viscous heating, resume, bad input."""

import numpy as np
import pytest

import edmd
from edmd import reference
from edmd.engine import state as E

from conftest import collision_sequence, engine_arrays


def _state(n, dim, eta, seed, rate, **kw):
    return edmd.State.random(n, dim, packing_fraction=eta, seed=seed, **kw).sheared(rate)


def _fold_difference(a, b, box):
    d = a - b
    return d - box * np.round(d / box)


@pytest.mark.parametrize(
    "dim,eta,rate,eps",
    [(2, 0.25, 0.3, 1.0), (2, 0.05, 0.3, 0.8), (3, 0.15, 0.5, 1.0), (3, 0.3, 0.2, 0.9)],
)
def test_sheared_engine_matches_oracle(dim, eta, rate, eps):
    """Collision by collision, the folded engine (cells sliding with the images) and the
    unfolded oracle (no wrapping, images by their offset) agree; strong shear so that many
    pairs meet across the sliding boundary."""
    n = 24 if dim == 2 else 30
    state = _state(n, dim, eta, 5, rate)
    collisions = 2 * n  # as in test_oracle: chaos has amplified round-off by only ~e^2
    ref = reference.run(state, restitution=eps, collisions=collisions, shear_rate=rate)
    sim = edmd.Simulation(state, restitution=eps, shear_rate=rate)
    pairs, times = collision_sequence(sim, collisions)
    np.testing.assert_array_equal(np.array(pairs), ref.pairs)
    # round-off grows as in the periodic box (2D η = 0.05, ε = 0.8: times 1.6e-9 apart after 48
    # collisions sheared, 2.6e-10 unsheared), a little faster as the shear heats the gas
    np.testing.assert_allclose(times, ref.times, rtol=1e-8, atol=1e-8)
    end = sim.state
    assert np.max(np.abs(_fold_difference(end.positions, ref.state.positions, end.box))) < 1e-8
    np.testing.assert_allclose(end.velocities, ref.state.velocities, rtol=1e-8, atol=1e-8)
    assert sim.dissipated_energy == pytest.approx(ref.dissipated, rel=1e-9, abs=1e-12)
    assert sim.virial_sum == pytest.approx(ref.virial, rel=1e-9)
    # the oracle's pairs really met across the boundary: the test exercises the images
    crossing = np.abs(np.diff(ref.state.positions[ref.pairs][:, :, 1], axis=1)) > 0.5 * state.box[1]
    assert crossing.any()


def test_sheared_rough_particles_match_oracle():
    rough = edmd.ConstantRoughness(0.4)
    state = _state(24, 2, 0.2, 9, 0.5, spin_temperature=1.0)
    ref = reference.run(state, restitution=0.9, collisions=60, shear_rate=0.5, roughness=rough)
    sim = edmd.Simulation(state, restitution=0.9, shear_rate=0.5, roughness=rough)
    pairs, _ = collision_sequence(sim, 60)
    np.testing.assert_array_equal(np.array(pairs), ref.pairs)
    np.testing.assert_allclose(
        sim.angular_velocities, ref.state.angular_velocities, rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(sim.state.velocities, ref.state.velocities, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
def test_viscous_heating_is_booked_exactly(dim):
    """Elastic: the energy changes only by the boundary's work (crossings and collisions with
    images), to round-off; the particles never overlap, images included."""
    state = _state(300 if dim == 2 else 400, dim, 0.3, 2, 0.2)
    sim = edmd.Simulation(state, shear_rate=0.2)
    e0 = state.kinetic_energy
    sim.run(collisions=20 * state.n)
    a = engine_arrays(sim)
    records = 0.5 * np.sum(a["mass"][:, None] * a["P"][:, 3 : 3 + dim] ** 2)
    assert sim.shear_work > 0.1 * e0  # it heats
    assert records - e0 == pytest.approx(sim.shear_work, rel=1e-10)
    assert a["fs"][E.ENERGY] == pytest.approx(records, rel=1e-12)
    end = sim.state
    pos, box, delta = end.positions, end.box, sim.shear_offset
    dy = pos[:, None, 1] - pos[None, :, 1]
    row = np.round(dy / box[1])
    d = pos[:, None, :] - pos[None, :, :]
    d[..., 1] -= row * box[1]
    d[..., 0] -= row * delta
    d -= box * np.round(d / box)
    r = np.sqrt(np.sum(d * d, axis=-1))
    np.fill_diagonal(r, np.inf)
    assert r.min() > 1.0 - 1e-9
    assert np.all((pos >= 0) & (pos < box))


def test_inelastic_shear_reaches_a_steady_state():
    """Heating by the boundary balances the collisions' losses: the peculiar temperature
    levels off, and the work equals the dissipation plus the change of energy."""
    state = _state(400, 2, 0.2, 4, 0.5)
    sim = edmd.Simulation(state, 0.8, shear_rate=0.5)
    temps = []
    for _ in range(6):
        sim.run(collisions=10 * state.n)
        temps.append(sim.translational_temperature)
    assert np.std(temps[2:]) < 0.2 * np.mean(temps[2:])
    a = engine_arrays(sim)
    records = 0.5 * np.sum(a["mass"][:, None] * a["P"][:, 3:5] ** 2)
    assert records - state.kinetic_energy == pytest.approx(
        sim.shear_work - sim.dissipated_energy, rel=1e-9, abs=1e-9
    )


def test_sheared_run_resumes_bit_identically(tmp_path):
    state = _state(200, 2, 0.3, 6, 0.4)
    one = edmd.Simulation(state, 0.9, shear_rate=0.4)
    one.run(collisions=3000)
    one.save(tmp_path / "c.npz")
    one.run(collisions=3000)
    two = edmd.Simulation.load(tmp_path / "c.npz")
    assert two.shear_rate == 0.4
    two.run(collisions=3000)
    a, b = one.state, two.state
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)
    assert one.shear_work == two.shear_work and one.shear_transfer == two.shear_transfer


def test_no_shear_is_the_periodic_box():
    state = edmd.State.random(300, 2, packing_fraction=0.3, seed=1)
    a = edmd.Simulation(state, 0.9).run(collisions=3000)
    b = edmd.Simulation(state, 0.9, shear_rate=0.0).run(collisions=3000)
    assert np.array_equal(a.state.positions, b.state.positions)
    assert b.shear_work == 0.0 and b.shear_transfer == 0.0


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(shear_rate=float("nan")), "shear_rate must be finite"),
        (dict(shear_rate="fast"), "shear_rate must be a number"),
        (dict(shear_rate=True), "shear_rate must be a number"),
        (dict(shear_rate=0.1, boundaries={"y": edmd.Wall()}), "drop walls"),
        (dict(shear_rate=0.1, scheme="neighbours"), "drop scheme='neighbours'"),
        (dict(shear_rate=0.1, driving=edmd.WhiteNoise(1.0, 1.0)), "drop driving"),
        (dict(shear_rate=0.1, rescale_every=100), "drop rescale_every or the shear"),
        (dict(shear_rate=0.1, transport=True), "drop shear or transport"),
    ],
)
def test_bad_shear_settings_are_refused(kw, match):
    state = edmd.State.random(
        100, 2, packing_fraction=0.2, seed=1, walls="y" if "boundaries" in kw else ""
    )
    with pytest.raises(edmd.InvalidParameterError, match=match):
        edmd.Simulation(state, **kw)


def test_shear_log_measures_a_positive_viscosity():
    """The plumbing, fast: the stress of a sheared elastic gas opposes the flow (η > 0) and its
    kinetic part dominates in a dilute gas."""
    from edmd.analysis import shear
    from edmd.observe import Every, ShearLog

    state = _state(500, 3, 0.05, 3, 0.1)
    sim = edmd.Simulation(state, shear_rate=0.1)
    log = ShearLog(Every(time=0.5))
    sim.attach(log)
    sim.run(time=150.0)
    r = shear.from_log(log, t_min=10.0, blocks=5)
    assert r.viscosity > 0 and r.pressure_xy < 0
    assert 0.5 < r.kinetic_share < 1.0
    assert r.temperature > 1.0  # heated
    np.testing.assert_allclose(log.work[-1], sim.shear_work)
    with pytest.raises(edmd.InvalidParameterError, match="blocks"):
        shear.from_log(log, t_min=1e9)


@pytest.mark.slow
def test_sheared_hard_spheres_have_the_enskog_viscosity():
    """Elastic spheres at η = 0.1 in weak shear (γ̇ ≈ 0.03 of the collision rate): η/η_Enskog
    per block at its own temperature is 1 within its error (measured 1.009 ± 0.011), and the
    mean flow is the imposed linear profile."""
    from edmd.analysis import shear, theory
    from edmd.observe import Every, ShearLog

    eta, rate = 0.1, 0.05
    state = _state(2000, 3, eta, 2, rate)
    sim = edmd.Simulation(state, shear_rate=rate)
    log = ShearLog(Every(time=0.25))
    sim.attach(log)
    sim.run(time=1000.0)
    r = shear.from_log(
        log, t_min=5.0, blocks=10, theory=lambda T: theory.enskog_shear_viscosity(eta, T)
    )
    assert abs(r.viscosity_ratio - 1.0) < max(3 * r.viscosity_ratio_err, 0.03)
    assert r.viscosity_ratio_err < 0.03
    st = sim.state
    c = sim.peculiar_velocities
    slope = np.polyfit(st.positions[:, 1], st.velocities[:, 0] - c[:, 0], 1)[0]
    assert slope == pytest.approx(rate, rel=1e-9)  # the peculiar frame is the imposed flow
    bins = np.linspace(0, st.box[1], 9)
    sums, counts = np.zeros(8), np.zeros(8)
    for _ in range(10):  # snapshots a few mean free times apart
        sim.run(time=3.0)
        st = sim.state
        k = np.clip(np.digitize(st.positions[:, 1], bins) - 1, 0, 7)
        sums += np.bincount(k, st.velocities[:, 0], 8)
        counts += np.bincount(k, minlength=8)
    centres = 0.5 * (bins[1:] + bins[:-1])
    fit = np.polyfit(centres, sums / counts, 1)[0]
    assert fit == pytest.approx(rate, rel=0.15)  # the mean flow really is linear


def test_a_sheared_run_directory_resumes_and_logs_the_peculiar_temperature(tmp_path):
    from conftest import assert_resume_matches

    cfg = {
        "system": {"n": 300, "packing_fraction": 0.2, "seed": 2},
        "model": {"restitution": 0.8},
        "boundary": {"shear_rate": 0.5},
        "record": {"thermo_every": 2.0},
    }
    table = assert_resume_matches(cfg, tmp_path, 16, 6)
    header = table.splitlines()[0].split(",")
    temps = [float(dict(zip(header, r.split(",")))["temperature"]) for r in table.splitlines()[1:]]
    # peculiar: the start is at T = 1 although the flow's own energy is ~ (γ̇ L)²/12 larger
    assert temps[0] == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize(
    "boundary,key",
    [
        ({"shear_rate": 0.1, "y": "wall"}, "boundary.y"),
        ({"shear_rate": 0.1, "y": "wall", "gravity": [0.0, -1.0]}, "boundary.y"),
    ],
)
def test_config_refuses_shear_with_walls(boundary, key):
    from edmd.io import config as _cfg

    with pytest.raises(edmd.ConfigError, match="drop the walls or the shear") as err:
        _cfg.validate_data({"system": {"n": 100, "packing_fraction": 0.1}, "boundary": boundary})
    assert key in str(err.value)


def test_version_9_checkpoints_load_as_unsheared(tmp_path):
    """Format 9 had no shear array: loading adds an unsheared one and the run goes on exactly."""
    from conftest import drop_kept_momentum, rewrite_checkpoint

    st = edmd.State.random(100, 2, packing_fraction=0.2, seed=5)
    whole = edmd.Simulation(st, 0.9).run(collisions=3000)
    part = edmd.Simulation(st, 0.9).run(collisions=1000)
    part.save(tmp_path / "c.npz")

    def as_v9(meta, data):
        assert meta["version"] == 12
        meta["version"] = 9
        del meta["shear_rate"], data["shear"]
        drop_kept_momentum(meta, data)  # nor format 11's kept momentum

    rewrite_checkpoint(tmp_path / "c.npz", tmp_path / "v9.npz", as_v9)
    resumed = edmd.Simulation.load(tmp_path / "v9.npz")
    assert resumed.shear_rate == 0.0
    resumed.run(collisions=2000)
    assert np.array_equal(whole.state.positions, resumed.state.positions)
