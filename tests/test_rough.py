"""Rough, spinning particles (edmd.roughness): the model objects, the collision rule against the
oracle (edmd.reference) and its conservation laws, smooth runs unchanged, spins in the API and
in checkpoints, and the two-temperature physics against kinetic theory."""

import hashlib
import math

import numpy as np
import pytest

import edmd
from edmd import dsmc, reference
from edmd import roughness as R
from edmd.analysis import rotation, theory
from edmd.engine import collide as C
from edmd.errors import CheckpointError, InvalidParameterError, InvalidStateError

from conftest import engine_arrays


def rough_state(dim, n, seed=17, spin=1.0, poly=True, eta=None):
    """A random state with mixed diameters and masses and Gaussian spins of scale ``spin``."""
    rng = np.random.default_rng(seed)
    kw = {}
    if poly:
        kw = {"diameters": rng.uniform(0.6, 1.4, n), "masses": rng.uniform(0.3, 3.0, n)}
    if eta is None:
        eta = 0.25 if dim == 2 else 0.15
    st = edmd.State.random(
        n=n, dim=dim, packing_fraction=eta, seed=int(rng.integers(1 << 30)), **kw
    )
    st.angular_velocities = spin * rng.normal(size=st.angular_velocities.shape)
    return st


def digest(sim) -> str:
    """A hash of everything the dynamics carries: positions, velocities, spins, time."""
    st = sim.state
    h = hashlib.sha256()
    for a in (st.positions, st.velocities, st.images, sim.angular_velocities, np.array([sim.time])):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------- the models


def test_models_validate_lower_and_round_trip():
    assert R.Smooth().lower(2)[0] == R.KIND_SMOOTH == C.ROUGH_SMOOTH
    assert R.KIND_CONSTANT == C.ROUGH_CONSTANT
    assert R.Smooth().lower(3).shape == (C.N_ROUGH,)
    m = R.ConstantRoughness(0.5)
    assert m.lower(2).tolist() == [1.0, 0.5, 0.5, 0.0]
    assert m.lower(3).tolist() == [1.0, 0.5, 0.4, 0.0]
    assert R.ConstantRoughness(0.5, inertia=0.3).lower(3).tolist() == [1.0, 0.5, 0.3, 0.0]
    assert R.KIND_WALTON == C.ROUGH_WALTON
    assert R.Walton(0.2, beta=0.6).lower(2).tolist() == [2.0, 0.6, 0.5, 0.2]
    for model in (
        R.Smooth(),
        m,
        R.ConstantRoughness(-1.0, inertia=0.25),
        R.Walton(0.3, beta=0.4, inertia=0.3),
    ):
        assert R.from_dict(model.to_dict()) == model
    assert R.from_dict(None) == R.Smooth()
    assert R.as_roughness(None) == R.Smooth()
    assert R.as_roughness(0.7) == R.ConstantRoughness(0.7)
    for bad in (1.5, -1.01, float("nan"), "rough"):
        with pytest.raises(InvalidParameterError, match="beta"):
            R.ConstantRoughness(bad)
    for bad in (0.0, -0.4, float("inf")):
        with pytest.raises(InvalidParameterError, match="inertia"):
            R.ConstantRoughness(0.5, inertia=bad)
    for bad in (-0.1, float("nan"), "x"):
        with pytest.raises(InvalidParameterError, match="friction"):
            R.Walton(bad)
    with pytest.raises(InvalidParameterError, match="beta"):
        R.Walton(0.3, beta=2.0)
    with pytest.raises(InvalidParameterError, match="bool"):
        R.as_roughness(True)
    with pytest.raises(InvalidParameterError, match="unknown roughness model"):
        R.from_dict({"kind": "coulomb"})


def test_state_spins_are_validated():
    st = edmd.State.random(n=10, dim=2, packing_fraction=0.2, seed=1)
    assert st.angular_velocities.shape == (10, 1) and not st.spinning
    st.angular_velocities = np.arange(10.0)  # one number per disk: ω_z
    assert st.angular_velocities.shape == (10, 1) and st.spinning
    assert st.copy().angular_velocities[3, 0] == 3.0
    with pytest.raises(InvalidStateError, match=r"shape \(10, 1\)"):
        st.angular_velocities = np.zeros((10, 3))
    with pytest.raises(InvalidStateError, match="NaN"):
        st.angular_velocities = np.full(10, np.nan)
    st3 = edmd.State.random(n=10, dim=3, packing_fraction=0.1, seed=1)
    assert st3.angular_velocities.shape == (10, 3)
    with pytest.raises(InvalidStateError, match=r"shape \(10, 3\)"):
        edmd.State(st3.positions, st3.velocities, st3.box, angular_velocities=np.zeros(10))


def test_a_spinning_state_needs_a_rough_run():
    st = rough_state(2, 12)
    with pytest.raises(InvalidParameterError, match="roughness"):
        edmd.Simulation(st)


# ---------------------------------------------------------------------------- one collision


def one_collision(dim, beta, eps, seed):
    """Random pre-collision data of one pair in contact, through the oracle's rule."""
    rng = np.random.default_rng(seed)
    e = rng.normal(size=dim)
    e /= np.linalg.norm(e)
    v = rng.normal(size=(2, dim))
    if (v[0] - v[1]) @ e > 0:
        v = v[::-1].copy()
    m = rng.uniform(0.3, 3.0, 2)
    radius = rng.uniform(0.3, 0.7, 2)
    model = R.ConstantRoughness(beta, inertia=rng.uniform(0.2, 0.7))
    q = model.shape_factor(dim)
    inertia = q * m * radius**2
    omega = np.zeros((2, 3))
    omega[:, 3 - (1 if dim == 2 else 3) :] = rng.normal(size=(2, 1 if dim == 2 else 3))
    return e, v, omega, m, radius, inertia, model, q


def as3(x, dim):
    """A d-vector as a 3-vector (z = 0 in 2D)."""
    out = np.zeros(3)
    out[:dim] = x
    return out


def contact_velocity(v, w, radius, e3, dim):
    """Relative velocity of the contact points of particles 0 and 1 (normal e3 from 1 to 0)."""
    return as3(v[0], dim) - as3(v[1], dim) - np.cross(radius[0] * w[0] + radius[1] * w[1], e3)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [-1.0, -0.5, 0.0, 0.7, 1.0])
@pytest.mark.parametrize("eps", [1.0, 0.6])
def test_rule_conserves_and_dissipates_what_the_formula_says(dim, beta, eps):
    for seed in range(5):
        e, v, omega, m, radius, inertia, model, q = one_collision(dim, beta, eps, seed)
        v0, w0 = v.copy(), omega.copy()
        g = float((v[0] - v[1]) @ e)
        e3 = as3(e, dim)
        u0 = contact_velocity(v0, w0, radius, e3, dim)
        ut0 = u0 - (u0 @ e3) * e3
        lost = reference._rough_collision(0, 1, e, g, eps, model, v, omega, m, radius, inertia)
        u1 = contact_velocity(v, omega, radius, e3, dim)
        # the model: g_n' = -eps g_n, g_t' = -beta g_t
        assert u1 @ e3 == pytest.approx(-eps * g, abs=1e-12)
        np.testing.assert_allclose(u1 - (u1 @ e3) * e3, -beta * ut0, atol=1e-12)
        # linear momentum, and each particle's angular momentum about the contact point,
        # I ω + m (r − r_c) × v (positions relative to particle 0's centre)
        np.testing.assert_allclose(m @ v, m @ v0, atol=1e-12)
        contact = -radius[0] * e3
        for k, centre in ((0, np.zeros(3)), (1, -(radius[0] + radius[1]) * e3)):
            after = inertia[k] * omega[k] + m[k] * np.cross(centre - contact, as3(v[k], dim))
            before = inertia[k] * w0[k] + m[k] * np.cross(centre - contact, as3(v0[k], dim))
            np.testing.assert_allclose(after, before, atol=1e-12)
        mu = m[0] * m[1] / (m[0] + m[1])
        formula = (
            0.5 * (1 - eps**2) * mu * g * g + 0.5 * (1 - beta**2) * mu * q / (1 + q) * ut0 @ ut0
        )
        assert lost == pytest.approx(formula, rel=1e-10, abs=1e-13)
        if beta == -1.0:
            np.testing.assert_allclose(omega, w0, atol=1e-12)


# ---------------------------------------------------------------------------- the oracle


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [-0.5, 0.0, 0.7, 1.0])
def test_engine_matches_oracle(dim, beta):
    # ~3 collisions per particle, where chaos has amplified round-off little (test_oracle.py)
    n, collisions = 100, 150
    state = rough_state(dim, n, seed=23 + dim)
    eps = 0.8 if beta < 0.5 else 1.0
    model = R.ConstantRoughness(beta)
    ref = reference.run(state, restitution=eps, collisions=collisions, roughness=model)
    sim = edmd.Simulation(state, restitution=eps, roughness=model)
    sim.run(collisions=collisions)
    assert sim.time == pytest.approx(ref.time, rel=1e-9, abs=1e-9)
    end = sim.state
    dr = end.positions - ref.state.positions
    dr -= end.box * np.round(dr / end.box)
    assert np.max(np.abs(dr)) < 1e-9
    np.testing.assert_allclose(end.velocities, ref.state.velocities, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        sim.angular_velocities, ref.state.angular_velocities, rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(
        end.angular_velocities, ref.state.angular_velocities, rtol=1e-9, atol=1e-9
    )
    assert sim.dissipated_energy == pytest.approx(ref.dissipated, rel=1e-9, abs=1e-9)
    assert sim.virial_sum == pytest.approx(ref.virial, rel=1e-9)
    np.testing.assert_array_equal(
        sim.particle_collisions, np.bincount(ref.pairs.ravel(), minlength=n)
    )


# ---------------------------------------------------------------------------- smooth unchanged


@pytest.mark.parametrize("dim", [2, 3])
def test_beta_minus_one_is_the_smooth_engine_bit_for_bit(dim):
    state = rough_state(dim, 64, seed=5, spin=0.0)
    smooth = edmd.Simulation(state, restitution=0.9).run(collisions=3000)
    rough = edmd.Simulation(state, restitution=0.9, roughness=R.ConstantRoughness(-1.0)).run(
        collisions=3000
    )
    assert digest(smooth) == digest(rough)
    assert smooth.dissipated_energy == rough.dissipated_energy
    assert not np.any(rough.angular_velocities)
    # a smooth run carries no spin rows
    assert engine_arrays(smooth)["spin"].shape == (0, 3)


# ---------------------------------------------------------------------------- conservation


@pytest.mark.parametrize("dim", [2, 3])
def test_perfectly_rough_elastic_conserves_energy_and_momentum(dim):
    state = rough_state(dim, 200, seed=9, eta=0.3 if dim == 2 else 0.2)
    sim = edmd.Simulation(state, restitution=1.0, roughness=R.ConstantRoughness(1.0))
    inertia = sim.moments_of_inertia

    def energy(s):
        w = s.angular_velocities
        return s.state.kinetic_energy + 0.5 * np.sum(inertia * np.sum(w * w, axis=1))

    e0, p0 = energy(sim), sim.state.momentum
    sim.run(collisions=20_000)
    assert energy(sim) == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(sim.state.momentum, p0, atol=1e-11)
    assert abs(sim.dissipated_energy) < 1e-12 * e0
    # and energy does flow between translation and rotation
    f = 1 if dim == 2 else 3
    assert sim.rotational_temperature == pytest.approx(
        2 * 0.5 * np.sum(inertia * np.sum(sim.angular_velocities**2, axis=1)) / (f * sim.n)
    )


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize(("eps", "beta"), [(0.8, 0.5), (1.0, 1.0), (0.6, -0.3)])
def test_total_angular_momentum_is_conserved_away_from_the_boundaries(dim, eps, beta):
    """A cluster of rough, inelastic grains of mixed masses in the middle of a large periodic
    box, run while no grain reaches an image: the spins change, but spin plus orbital angular
    momentum about the origin, Σ I ω + Σ m r × v (r unwrapped), stays to round-off, whatever ε
    and β (every impulse acts at the contact point, equal and opposite). (Across a periodic
    boundary the pair's separation differs from the contact by a box vector, so the total is
    conserved only up to those image terms; a cluster away from the boundaries has none.)"""
    side, k = 200.0, (6 if dim == 2 else 4)
    axes = np.meshgrid(*[np.arange(k)] * dim, indexing="ij")
    grid = np.stack(axes, -1).reshape(-1, dim) * 1.15 + side / 2 - k * 0.575
    rng = np.random.default_rng(1)
    n = len(grid)
    v = rng.standard_normal((n, dim))
    state = edmd.State(grid, v - v.mean(0), np.full(dim, side), np.ones(n), rng.uniform(0.5, 2, n))
    state.angular_velocities = rng.normal(size=state.angular_velocities.shape)
    sim = edmd.Simulation(state, restitution=eps, roughness=R.ConstantRoughness(beta))

    def angular_momentum():
        r, u, m = sim.state.unwrapped_positions, sim.velocities, sim.state.masses
        spin = sim.moments_of_inertia[:, None] * sim.angular_velocities
        if dim == 2:
            orbital = np.sum(m * (r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]))
            return orbital + spin.sum(), spin.sum()
        return np.sum(m[:, None] * np.cross(r, u), axis=0) + spin.sum(axis=0), spin.sum(axis=0)

    total0, spin0 = angular_momentum()
    sim.run(time=10.0)
    total, spin = angular_momentum()
    assert sim.collisions > 40
    assert np.abs(sim.state.unwrapped_positions - side / 2).max() < side / 2 - 1
    np.testing.assert_allclose(total, total0, rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(spin - spin0)) > 0.1


@pytest.mark.parametrize("dim", [2, 3])
def test_dissipated_energy_is_the_total_energy_lost(dim):
    state = rough_state(dim, 150, seed=4)
    sim = edmd.Simulation(state, restitution=0.85, roughness=R.ConstantRoughness(0.3))
    inertia = sim.moments_of_inertia

    def energy():
        w = sim.angular_velocities
        return sim.state.kinetic_energy + 0.5 * np.sum(inertia * np.sum(w * w, axis=1))

    e0 = energy()
    sim.run(collisions=5000)
    assert e0 - energy() == pytest.approx(sim.dissipated_energy, rel=1e-9)


def test_rescaling_keeps_spins_in_true_units():
    # rescaling is a change of engine units (plus removing the centre-of-mass drift, which the
    # random state has not): the run must be the same physics with and without it
    state = rough_state(2, 120, seed=8, poly=False)
    # (a few collisions per particle: rescaling rounds, and chaos amplifies round-off)
    plain = edmd.Simulation(state, restitution=0.8, roughness=0.4).run(collisions=300)
    scaled = edmd.Simulation(state, restitution=0.8, roughness=0.4, rescale_every=50).run(
        collisions=300
    )
    assert scaled.counters.rescales > 0 and scaled.velocity_scale != 1.0
    assert scaled.time == pytest.approx(plain.time, rel=1e-6)
    np.testing.assert_allclose(
        scaled.angular_velocities, plain.angular_velocities, rtol=1e-6, atol=1e-8
    )
    assert scaled.rotational_temperature == pytest.approx(plain.rotational_temperature, rel=1e-6)


def test_the_engines_energy_sum_holds_the_spins_through_rescaling():
    # the sum sets the collapse detector's speed scale: were it translational only after a
    # rescaling, the rotational losses would drive it negative in a rough cooling run
    from edmd.engine import state as E

    state = rough_state(3, 120, seed=6, poly=False, spin=3.0)
    for every in (None, 300):
        sim = edmd.Simulation(state, restitution=0.8, roughness=0.9, rescale_every=every)
        sim.run(collisions=1000)
        s = sim.velocity_scale
        w = sim.angular_velocities
        total = (
            (
                sim.state.kinetic_energy
                + 0.5 * np.sum(sim.moments_of_inertia * np.sum(w * w, axis=1))
            )
            * s
            * s
        )
        assert engine_arrays(sim)["fs"][E.ENERGY] == pytest.approx(total, rel=1e-9)


def test_resort_moves_the_spins_with_their_particles():
    state = rough_state(2, 200, seed=12)
    a = edmd.Simulation(state, restitution=0.9, roughness=0.5).run(collisions=4000)
    b = edmd.Simulation(state, restitution=0.9, roughness=0.5, resort_every=700).run(
        collisions=4000
    )
    np.testing.assert_allclose(b.angular_velocities, a.angular_velocities, rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------------------- API and files


def test_read_outs_are_true_units_in_the_users_order():
    state = rough_state(3, 40, seed=2)
    sim = edmd.Simulation(state, roughness=R.ConstantRoughness(0.5, inertia=0.3))
    np.testing.assert_array_equal(sim.angular_velocities, state.angular_velocities)
    np.testing.assert_allclose(
        sim.moments_of_inertia, 0.3 * state.masses * (0.5 * state.diameters) ** 2
    )
    w = state.angular_velocities
    assert sim.rotational_temperature == pytest.approx(
        np.sum(sim.moments_of_inertia * np.sum(w * w, axis=1)) / (3 * 40)
    )
    assert sim.translational_temperature == pytest.approx(state.temperature)
    # a copy: writing to it does not touch the run
    sim.angular_velocities[:] = 0.0
    assert sim.rotational_temperature > 0
    np.testing.assert_array_equal(sim.state.angular_velocities, state.angular_velocities)


@pytest.mark.parametrize("dim", [2, 3])
def test_checkpoint_resumes_a_rough_run_bit_for_bit(dim, tmp_path):
    state = rough_state(dim, 80, seed=31)
    kw = {
        "restitution": 0.9,
        "roughness": R.ConstantRoughness(0.6, inertia=0.35),
        "rescale_every": 400,
    }
    whole = edmd.Simulation(state, **kw).run(collisions=2000)
    part = edmd.Simulation(state, **kw).run(collisions=900)
    part.save(tmp_path / "c.npz")
    resumed = edmd.Simulation.load(tmp_path / "c.npz")
    assert resumed.roughness == kw["roughness"]
    resumed.run(collisions=1100)
    assert digest(resumed) == digest(whole)
    assert resumed.dissipated_energy == whole.dissipated_energy


def test_checkpoint_of_a_smooth_run_has_no_spins_and_old_files_load_smooth(tmp_path):
    import json

    state = rough_state(2, 30, seed=3, spin=0.0)
    sim = edmd.Simulation(state).run(collisions=100)
    sim.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as z:
        data = {k: z[k] for k in z.files}
    assert data["spin"].shape == (0, 3)
    # the same file as version 8 wrote it: no spins, no roughness
    meta = json.loads(bytes(data.pop("meta")).decode())
    meta["version"] = 8
    meta.pop("roughness")
    data.pop("spin"), data.pop("roughness")
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(tmp_path / "v8.npz", **data)
    old = edmd.Simulation.load(tmp_path / "v8.npz")
    assert old.roughness == R.Smooth()
    assert digest(old.run(collisions=200)) == digest(sim.run(collisions=200))


def _rewrite(path, out, change):
    import json

    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(bytes(data.pop("meta")).decode())
    change(meta, data)
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(out, **data)


def test_checkpoint_spins_and_roughness_are_checked(tmp_path):
    state = rough_state(2, 30, seed=3)
    sim = edmd.Simulation(state, roughness=0.5).run(collisions=50)
    path = tmp_path / "r.npz"
    sim.save(path)

    def lost_rows(meta, data):
        data["spin"] = np.zeros((0, 3))

    def nan_spin(meta, data):
        data["spin"][3, 2] = np.nan

    def xy_spin_in_2d(meta, data):
        data["spin"][1, 0] = 0.5

    def other_beta(meta, data):
        meta["roughness"]["beta"] = 0.25

    def bad_kind(meta, data):
        data["roughness"][0] = 7.0

    for change, match in (
        (lost_rows, "spin"),
        (nan_spin, "not finite"),
        (xy_spin_in_2d, "z component"),
        (other_beta, "roughness"),
        (bad_kind, "roughness kind"),
    ):
        _rewrite(path, tmp_path / "bad.npz", change)
        with pytest.raises(CheckpointError, match=match):
            edmd.Simulation.load(tmp_path / "bad.npz")


# ---------------------------------------------------------------------------- kinetic theory


def monte_carlo_energy_changes(dim, eps, beta, T_tr, T_rot, samples, seed=0):
    """Mean change of a pair's translational and rotational energy per collision, and their
    standard errors, from the oracle's collision rule applied to pairs drawn from Maxwellians
    at T_tr and T_rot (unit masses and diameters), weighted by the collision rate |g_n|."""
    rng = np.random.default_rng(seed)
    model = R.ConstantRoughness(beta)
    f = 1 if dim == 2 else 3
    m, radius = np.ones(2), np.full(2, 0.5)
    inertia = model.shape_factor(dim) * m * radius**2
    rows = []
    for _ in range(samples):
        v = rng.normal(size=(2, dim)) * np.sqrt(T_tr)
        omega = np.zeros((2, 3))
        omega[:, 3 - f :] = rng.normal(size=(2, f)) * np.sqrt(T_rot / inertia[0])
        e = rng.normal(size=dim)
        e /= np.linalg.norm(e)
        g = float((v[0] - v[1]) @ e)
        if g >= 0:  # receding: no collision (weight 0)
            continue
        tr0, rot0 = 0.5 * np.sum(v * v), 0.5 * inertia[0] * np.sum(omega * omega)
        reference._rough_collision(0, 1, e, g, eps, model, v, omega, m, radius, inertia)
        rows.append((-g, 0.5 * np.sum(v * v) - tr0, 0.5 * inertia[0] * np.sum(omega**2) - rot0))
    w, d_tr, d_rot = np.array(rows).T
    out = []
    for d in (d_tr, d_rot):
        mean = np.sum(w * d) / np.sum(w)
        out.append((mean, np.std(w * d - mean * w) / np.sqrt(w.size) / np.mean(w)))
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps,beta", [(0.9, 0.5), (0.7, 0.0), (1.0, -0.6)])
def test_theory_coefficients_are_the_rules_average_over_maxwellian_pairs(dim, eps, beta):
    T_tr, T_rot = 1.0, 0.6
    (tr, tr_err), (rot, rot_err) = monte_carlo_energy_changes(
        dim, eps, beta, T_tr, T_rot, 15_000, seed=dim
    )
    a_tt, a_tr, a_rt, a_rr = theory.rough_energy_coefficients(eps, beta, dim)
    assert abs(tr - (-a_tt * T_tr + a_tr * T_rot)) < 4 * tr_err
    assert abs(rot - (a_rt * T_tr - a_rr * T_rot)) < 4 * rot_err
    assert tr_err < 0.015 and rot_err < 0.015


def test_theory_limits():
    for dim in (2, 3):
        # perfectly rough and elastic: equipartition, no cooling
        assert theory.rough_hcs_temperature_ratio(1.0, 1.0, dim) == pytest.approx(1.0)
        assert theory.rough_hcs_cooling_rate_per_collision(1.0, 1.0, dim) == pytest.approx(
            0.0, abs=1e-12
        )
        # smooth: translation cools at Haff's rate and the spins keep their temperature
        d_tr, d_rot = theory.rough_temperature_rates(1.0, 0.7, 0.8, -1.0, dim)
        assert d_tr == pytest.approx(-theory.haff_cooling_rate_per_collision(0.8, dim))
        assert d_rot == 0.0
        # nearly smooth: the cooling state is one of slowly decaying spins that feed the
        # translation, so both decay ever slower (the singular quasi-smooth limit)
        assert theory.rough_hcs_temperature_ratio(0.8, -0.99, dim) > 100
        assert theory.rough_hcs_cooling_rate_per_collision(0.8, -0.99, dim) < 0.01
        # at the stationary ratio both temperatures decay at the HCS rate
        r = theory.rough_hcs_temperature_ratio(0.85, 0.3, dim)
        zeta = theory.rough_hcs_cooling_rate_per_collision(0.85, 0.3, dim)
        d_tr, d_rot = theory.rough_temperature_rates(1.0, r, 0.85, 0.3, dim)
        assert d_tr == pytest.approx(-zeta) and d_rot / r == pytest.approx(-zeta)
        # arrays broadcast
        assert theory.rough_hcs_temperature_ratio(0.9, np.array([0.0, 0.5]), dim).shape == (2,)
    with pytest.raises(InvalidParameterError, match="beta"):
        theory.rough_hcs_temperature_ratio(0.9, -1.0, 2)
    with pytest.raises(InvalidParameterError, match="beta"):
        theory.rough_energy_coefficients(0.9, 1.2, 3)


def test_two_temperatures_of_maxwellian_samples():
    rng = np.random.default_rng(3)
    n = 20_000
    m = rng.uniform(0.5, 2.0, n)
    inertia = 0.4 * m * 0.25
    v = rng.normal(size=(n, 3)) * np.sqrt(1.5 / m)[:, None]
    w = rng.normal(size=(n, 3)) * np.sqrt(0.6 / inertia)[:, None]
    res = rotation.two_temperatures(v, w, m, inertia, theory_ratio=0.4)
    assert res.T_tr == pytest.approx(1.5, rel=0.02)
    assert res.T_rot == pytest.approx(0.6, rel=0.02)
    assert res.ratio == pytest.approx(0.4, rel=0.03)
    assert abs(res.a2_tr) < 0.03 and abs(res.a2_rot) < 0.03
    assert res.snapshots == 1 and np.isnan(res.T_tr_err)
    # masses drawn at random: every particle is a species of its own
    assert res.species_counts.tolist() == [1] * n
    assert res.species_inertia == pytest.approx(0.1 * res.species_masses)
    # several snapshots: the mean and its error over snapshots
    many = rotation.two_temperatures(np.stack([v, v]), np.stack([w, 2 * w]), m, inertia)
    assert many.T_rot == pytest.approx(2.5 * res.T_rot) and many.snapshots == 2
    # snapshots at different temperatures (a cooling gas): the cumulants are each snapshot's,
    # averaged; pooled raw, the spread of temperatures alone would give a2 ≈ 0.37 here
    hot_cold = rotation.two_temperatures(np.stack([v, 0.5 * v]), np.stack([w, 0.2 * w]), m, inertia)
    assert hot_cold.a2_tr == pytest.approx(res.a2_tr, abs=1e-12)
    assert hot_cold.a2_rot == pytest.approx(res.a2_rot, abs=1e-12)
    assert hot_cold.a11 == pytest.approx(res.a11, abs=1e-12)
    # the 2D spins (ω_z) go with 2D velocities
    with pytest.raises(InvalidParameterError, match="do not go with"):
        rotation.two_temperatures(v[:, :2], w, m, inertia)
    res.to_json()


def equilibrium_ratio(dim, n, eta, cpp_relax, samples, seed=0):
    """T_rot/T_tr of a perfectly rough elastic gas started without spins: the series."""
    state = edmd.State.random(n=n, dim=dim, packing_fraction=eta, seed=seed)
    sim = edmd.Simulation(state, restitution=1.0, roughness=R.ConstantRoughness(1.0))
    sim.run(collisions=int(cpp_relax * n / 2))
    c, t_tr, t_rot = [], [], []
    for _ in range(samples):
        sim.run(collisions=n // 2)
        c.append(sim.collisions_per_particle)
        t_tr.append(sim.translational_temperature)
        t_rot.append(sim.rotational_temperature)
    return rotation.temperature_ratio(c, t_tr, t_rot, blocks=10)


@pytest.mark.parametrize("dim", [2, 3])
def test_perfectly_rough_elastic_gas_reaches_equipartition(dim):
    n = 400
    # four replicas: one run's block error (10 blocks) is itself uncertain, and over 18 seeds
    # the runs' scatter was about 1.3 times the errors they report (0.0125 against 0.010)
    runs = [
        equilibrium_ratio(dim, n, 0.2 if dim == 2 else 0.1, 20, 200, seed=dim + 10 * k)
        for k in range(4)
    ]
    mean = np.mean([r.mean for r in runs])
    err = np.sqrt(np.sum([r.mean_err**2 for r in runs])) / len(runs)
    # equipartition over the degrees of freedom: the total momentum is fixed, so translation
    # has d (N − 1) of them, rotation f N, and T_tr = Σ m v²/(d N) falls short by (N − 1)/N
    expected = n / (n - 1)
    assert abs(mean - expected) < 4 * err
    assert err < 0.01
    # and it started far from it: the spins relax within the first collisions
    assert equilibrium_ratio(dim, n, 0.2 if dim == 2 else 0.1, 0, 2, seed=dim).ratio[0] < 0.9


def hcs_ratio(dim, eps, beta, n, eta, c_lo, c_hi, replicas):
    """T_rot/T_tr in the homogeneous cooling state, averaged over c in [c_lo, c_hi] and over
    replicas (mean and standard error over replicas), −d ln T_tr/dc likewise, and the
    cumulants (a2_tr, a2_rot, a11) averaged over the same samples and replicas. A dilute gas in
    a small box (about 10 mean free paths), which stays homogeneous that long; spins drawn at
    the Maxwellian theory's ratio, as :func:`dsmc_hcs` draws them."""
    r0 = theory.rough_hcs_temperature_ratio(eps, beta, dim)
    ratios, rates, cumulants = [], [], []
    for rep in range(replicas):
        state = edmd.State.random(n=n, dim=dim, packing_fraction=eta, seed=100 + rep)
        model = R.ConstantRoughness(beta)
        inertia = model.shape_factor(dim) * 0.25
        rng = np.random.default_rng(rep)
        # spins drawn near the expected ratio, so that the relaxation is short
        state.angular_velocities = rng.normal(size=state.angular_velocities.shape) * np.sqrt(
            r0 * state.temperature / inertia
        )
        sim = edmd.Simulation(state, restitution=eps, roughness=model, rescale_every=5 * n)
        sim.run(collisions=int(c_lo * n / 2))
        c, t_tr, t_rot, moments = [], [], [], []
        while sim.collisions_per_particle < c_hi:
            sim.run(collisions=n // 4)
            c.append(sim.collisions_per_particle)
            # true temperatures: the rescaling changes only the engine's units
            t_tr.append(sim.translational_temperature)
            t_rot.append(sim.rotational_temperature)
            snap = rotation.two_temperatures(
                sim.velocities, sim.angular_velocities, 1.0, sim.moments_of_inertia
            )
            moments.append((snap.a2_tr, snap.a2_rot, snap.a11))
        ratios.append(np.mean(np.array(t_rot) / np.array(t_tr)))
        rates.append(-np.polyfit(c, np.log(t_tr), 1)[0])
        cumulants.append(np.mean(moments, axis=0))
    ratios, rates = np.array(ratios), np.array(rates)
    return (
        ratios.mean(),
        ratios.std(ddof=1) / np.sqrt(replicas),
        rates.mean(),
        rates.std(ddof=1) / np.sqrt(replicas),
        np.mean(cumulants, axis=0),
    )


def dsmc_hcs(dim, eps, beta, c_lo, c_hi, seeds, n=10000):
    """The same averages from the Boltzmann equation (edmd.dsmc, rough): T_rot/T_tr over c in
    [c_lo, c_hi] (mean and standard error over seeds) and the cumulants (a2_tr, a2_rot, a11),
    from the same start (Maxwellian, spins at the Maxwellian theory's ratio), so that the same
    stretch of the relaxation is averaged."""
    r0 = theory.rough_hcs_temperature_ratio(eps, beta, dim)
    ratios, cumulants = [], []
    for seed in range(seeds):
        run = dsmc.homogeneous(
            n,
            dim,
            eps,
            collisions_per_particle=c_hi,
            roughness=beta,
            spin_temperature=r0,
            sample_every=0.25,
            seed=seed,
        )
        sel = run.c >= c_lo
        ratios.append(run.temperature_ratio[sel].mean())
        cumulants.append([x[sel].mean() for x in (run.a2, run.a2_rotational, run.a11)])
    ratios = np.array(ratios)
    return ratios.mean(), ratios.std(ddof=1) / np.sqrt(seeds), np.mean(cumulants, axis=0)


#: the measured HCS ratio lies up to 6 % below the Maxwellian theory (the velocity and spin
#: distributions are not Gaussian: DSMC of the Boltzmann equation lies as far below it,
#: −5.0 … +0.5 %, for the (ε, β) below), while the cooling rate per collision agrees within 1 %
HCS_TOL = 0.07
RATE_TOL = 0.03
#: the engine's ratio against DSMC's (the same window of c from the same start): within 3
#: standard errors plus this, for the gas at η = 0.02 in a box of about 10 mean free paths;
#: measured −2.6 … +1.8 % for the (ε, β) below (3D within 0.8 %)
DSMC_TOL = 0.015
#: the cumulants a2_tr, a2_rot and a11 of the engine's gas against DSMC's: measured within
#: 0.010, 0.021 and 0.019 (2D, N = 500: noisier) and 0.004, 0.015, 0.002 (3D), where a2_rot
#: itself is 0.03–0.16 and a11 up to 0.10
CUMULANT_TOL = 0.03


def check_hcs(dim, eps, beta, replicas):
    n = 500 if dim == 2 else 1000
    r, r_err, rate, _, cumulants = hcs_ratio(dim, eps, beta, n, 0.02, 5, 25, replicas)
    r_th = theory.rough_hcs_temperature_ratio(eps, beta, dim)
    assert abs(r / r_th - 1) < HCS_TOL
    zeta = theory.rough_hcs_cooling_rate_per_collision(eps, beta, dim)
    assert abs(rate / zeta - 1) < RATE_TOL
    r_dsmc, r_dsmc_err, cumulants_dsmc = dsmc_hcs(dim, eps, beta, 5, 25, 4)
    assert abs(r - r_dsmc) < 3 * math.hypot(r_err, r_dsmc_err) + DSMC_TOL * r_dsmc
    assert np.all(np.abs(cumulants - cumulants_dsmc) < CUMULANT_TOL)
    return r, r_err, cumulants, cumulants_dsmc


@pytest.mark.parametrize("dim", [2, 3])
def test_hcs_temperature_ratio_against_maxwellian_theory_and_dsmc(dim):
    eps, beta = 0.9, 0.5
    r, r_err, _, _ = check_hcs(dim, eps, beta, 6)
    assert r_err < 0.02 * theory.rough_hcs_temperature_ratio(eps, beta, dim)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps,beta", [(0.9, 0.0), (0.8, 0.5), (0.95, -0.5), (0.7, 0.9)])
def test_hcs_temperature_ratio_against_maxwellian_theory_and_dsmc_more(dim, eps, beta):
    check_hcs(dim, eps, beta, 12)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [0.0, 0.5, -0.5])
def test_white_noise_temperature_ratio_against_theory_and_dsmc(dim, beta):
    """Rough grains heated by white noise on their velocities settle at T_rot/T_tr =
    q (1 + β)/(1 + 2q − β) in the Maxwellian approximation (the spins' own balance, whatever ε).
    The Boltzmann equation (DSMC, continuous noise) lies 0.5–3 % below it, and the engine
    (η = 0.02, ten kicks per collision) on DSMC's value within 3 % plus 3 standard errors.
    Measured: DSMC −2.7 … −0.5 %, the engine within 2.1 % of DSMC."""
    eps = 0.8
    r_th = theory.rough_white_noise_temperature_ratio(beta, dim)
    boltzmann = dsmc.homogeneous(
        5000,
        dim,
        eps,
        collisions_per_particle=60,
        driving=edmd.WhiteNoise(1.0, 1.0),
        roughness=beta,
        spin_temperature=r_th,
        sample_every=0.5,
        seed=1,
    )
    r_dsmc = boltzmann.temperature_ratio[boltzmann.c >= 10].mean()
    assert -0.05 < r_dsmc / r_th - 1 < 0.0
    n = 500 if dim == 2 else 1000
    state = edmd.State.random(n, dim, packing_fraction=0.02, seed=3)
    model = R.ConstantRoughness(beta)
    rng = np.random.default_rng(1)
    state.angular_velocities = rng.normal(size=state.angular_velocities.shape) * np.sqrt(
        r_th / (model.shape_factor(dim) * 0.25)
    )
    omega = theory.enskog_collision_frequency(0.02, 1.0, dim=dim)
    # noise that balances the smooth cooling at T = 1; the spins' losses make T_tr lower
    noise = edmd.WhiteNoise((1 - eps**2) / dim * omega, 10 * omega)
    sim = edmd.Simulation(state, restitution=eps, roughness=model, driving=noise)
    sim.run(collisions=10 * n)
    ratios = []
    for _ in range(200):
        sim.run(collisions=n // 4)
        ratios.append(sim.rotational_temperature / sim.translational_temperature)
    # 200 samples 0.5 collisions per particle apart: about 20 independent ones
    r, r_err = np.mean(ratios), np.std(ratios) / np.sqrt(20)
    assert abs(r - r_dsmc) < 0.03 * r_dsmc + 3 * r_err
    assert theory.rough_white_noise_temperature_ratio(1.0, dim) == pytest.approx(1.0)


def test_random_states_can_spin():
    plain = edmd.State.random(n=50, dim=3, packing_fraction=0.1, seed=4)
    st = edmd.State.random(
        n=50, dim=3, packing_fraction=0.1, seed=4, spin_temperature=0.3, inertia=0.25, masses=2.0
    )
    np.testing.assert_array_equal(st.positions, plain.positions)
    sim = edmd.Simulation(st, roughness=R.ConstantRoughness(0.5, inertia=0.25))
    assert sim.rotational_temperature == pytest.approx(0.3)
    again = edmd.State.random(
        n=50, dim=3, packing_fraction=0.1, seed=4, spin_temperature=0.3, inertia=0.25, masses=2.0
    )
    np.testing.assert_array_equal(again.angular_velocities, st.angular_velocities)
    assert edmd.State.random(
        n=20, dim=2, packing_fraction=0.1, seed=1, spin_temperature=1.0
    ).angular_velocities.shape == (20, 1)
    with pytest.raises(InvalidStateError, match="spin_temperature"):
        edmd.State.random(n=20, dim=2, packing_fraction=0.1, spin_temperature=-1.0)
    with pytest.raises(InvalidParameterError, match="inertia"):
        edmd.State.random(n=20, dim=2, packing_fraction=0.1, spin_temperature=1.0, inertia=0)


def test_walton_sticks_head_on_and_slides_grazing():
    model = R.Walton(0.25, beta=0.8)
    q = model.shape_factor(3)
    # head-on (small |g_t|): sticking, β0
    assert model.tangential(1.0, 0.01, eps=0.9, dim=3) == 0.8
    # grazing: on the Coulomb bound, the tangential impulse is μ × the normal one
    beta = model.tangential(0.05, 2.0, eps=0.9, dim=3)
    assert beta < 0.8
    mu_ij = 0.5
    assert (1 + beta) * mu_ij * q / (1 + q) * 2.0 == pytest.approx(0.25 * (1 + 0.9) * mu_ij * 0.05)
    assert R.Walton(0.0, beta=0.8).tangential(1.0, 1.0, eps=1.0) == -1.0  # μ = 0: smooth


@pytest.mark.parametrize("dim", [2, 3])
def test_walton_engine_matches_oracle(dim):
    n, collisions = 100, 150
    state = rough_state(dim, n, seed=41 + dim)
    # a friction at which both sticking and sliding collisions happen
    model = R.Walton(0.15, beta=0.6)
    ref = reference.run(state, restitution=0.85, collisions=collisions, roughness=model)
    sim = edmd.Simulation(state, restitution=0.85, roughness=model).run(collisions=collisions)
    assert sim.time == pytest.approx(ref.time, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(sim.state.velocities, ref.state.velocities, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        sim.angular_velocities, ref.state.angular_velocities, rtol=1e-9, atol=1e-9
    )
    assert sim.dissipated_energy == pytest.approx(ref.dissipated, rel=1e-9, abs=1e-9)
