"""Rough, spinning particles (edmd.roughness): the model objects, the collision rule against the
oracle (edmd.reference) and its conservation laws, smooth runs unchanged, spins in the API and
in checkpoints, and the two-temperature physics against kinetic theory."""

import hashlib

import numpy as np
import pytest

import edmd
from edmd import reference
from edmd import roughness as R
from edmd.engine import collide as C
from edmd.errors import CheckpointError, InvalidParameterError, InvalidStateError


def rough_state(dim, n, seed=17, spin=1.0, poly=True, eta=None):
    """A random state with mixed diameters and masses and Gaussian spins of scale ``spin``."""
    rng = np.random.default_rng(seed)
    kw = {}
    if poly:
        kw = dict(diameters=rng.uniform(0.6, 1.4, n), masses=rng.uniform(0.3, 3.0, n))
    if eta is None:
        eta = 0.25 if dim == 2 else 0.15
    st = edmd.State.random(n=n, dim=dim, packing_fraction=eta,
                           seed=int(rng.integers(1 << 30)), **kw)
    st.angular_velocities = spin * rng.normal(size=st.angular_velocities.shape)
    return st


def digest(sim) -> str:
    """A hash of everything the dynamics carries: positions, velocities, spins, time."""
    st = sim.state
    h = hashlib.sha256()
    for a in (st.positions, st.velocities, st.images, sim.angular_velocities,
              np.array([sim.time])):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------- the models

def test_models_validate_lower_and_round_trip():
    assert R.Smooth().lower(2)[0] == R.KIND_SMOOTH == C.ROUGH_SMOOTH
    assert R.KIND_CONSTANT == C.ROUGH_CONSTANT
    assert R.Smooth().lower(3).shape == (C.N_ROUGH,)
    m = R.ConstantRoughness(0.5)
    assert m.lower(2).tolist() == [1.0, 0.5, 0.5]
    assert m.lower(3).tolist() == [1.0, 0.5, 0.4]
    assert R.ConstantRoughness(0.5, inertia=0.3).lower(3).tolist() == [1.0, 0.5, 0.3]
    for model in (R.Smooth(), m, R.ConstantRoughness(-1.0, inertia=0.25)):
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
    with pytest.raises(InvalidParameterError, match="bool"):
        R.as_roughness(True)
    with pytest.raises(InvalidParameterError, match="unknown roughness model"):
        R.from_dict({"kind": "walton"})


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
    omega[:, 3 - (1 if dim == 2 else 3):] = rng.normal(size=(2, 1 if dim == 2 else 3))
    return e, v, omega, m, radius, inertia, model, q


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [-1.0, -0.5, 0.0, 0.7, 1.0])
@pytest.mark.parametrize("eps", [1.0, 0.6])
def test_rule_conserves_and_dissipates_what_the_formula_says(dim, beta, eps):
    for seed in range(5):
        e, v, omega, m, radius, inertia, model, q = one_collision(dim, beta, eps, seed)
        v0, w0 = v.copy(), omega.copy()
        g = float((v[0] - v[1]) @ e)
        e3 = np.zeros(3)
        e3[:dim] = e

        def contact_velocity(v, w):
            vi, vj = np.zeros(3), np.zeros(3)
            vi[:dim], vj[:dim] = v[0], v[1]
            return vi - vj - np.cross(radius[0] * w[0] + radius[1] * w[1], e3)

        u0 = contact_velocity(v0, w0)
        ut0 = u0 - (u0 @ e3) * e3
        lost = reference._rough_collision(0, 1, e, g, eps, model, v, omega, m, radius, inertia)
        u1 = contact_velocity(v, omega)
        # the model: g_n' = -eps g_n, g_t' = -beta g_t
        assert u1 @ e3 == pytest.approx(-eps * g, abs=1e-12)
        np.testing.assert_allclose(u1 - (u1 @ e3) * e3, -beta * ut0, atol=1e-12)
        # linear momentum, and each particle's angular momentum about the contact point
        np.testing.assert_allclose(m @ v, m @ v0, atol=1e-12)
        contact = -radius[0] * e3  # relative to particle 0's centre; particle 1 at -σ_01 e
        for k, centre in ((0, np.zeros(3)), (1, -(radius[0] + radius[1]) * e3)):
            def about_contact(vk, wk):
                vk3 = np.zeros(3)
                vk3[:dim] = vk
                return inertia[k] * wk + m[k] * np.cross(centre - contact, vk3)
            np.testing.assert_allclose(about_contact(v[k], omega[k]),
                                       about_contact(v0[k], w0[k]), atol=1e-12)
        mu = m[0] * m[1] / (m[0] + m[1])
        formula = (0.5 * (1 - eps**2) * mu * g * g
                   + 0.5 * (1 - beta**2) * mu * q / (1 + q) * ut0 @ ut0)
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
    np.testing.assert_allclose(sim.angular_velocities, ref.state.angular_velocities,
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(end.angular_velocities, ref.state.angular_velocities,
                               rtol=1e-9, atol=1e-9)
    assert sim.dissipated_energy == pytest.approx(ref.dissipated, rel=1e-9, abs=1e-9)
    assert sim.virial_sum == pytest.approx(ref.virial, rel=1e-9)
    np.testing.assert_array_equal(sim.particle_collisions,
                                  np.bincount(ref.pairs.ravel(), minlength=n))


# ---------------------------------------------------------------------------- smooth unchanged

@pytest.mark.parametrize("dim", [2, 3])
def test_beta_minus_one_is_the_smooth_engine_bit_for_bit(dim):
    state = rough_state(dim, 64, seed=5, spin=0.0)
    smooth = edmd.Simulation(state, restitution=0.9).run(collisions=3000)
    rough = edmd.Simulation(state, restitution=0.9,
                            roughness=R.ConstantRoughness(-1.0)).run(collisions=3000)
    assert digest(smooth) == digest(rough)
    assert smooth.dissipated_energy == rough.dissipated_energy
    assert not np.any(rough.angular_velocities)
    # a smooth run carries no spin rows
    assert smooth._a["spin"].shape == (0, 3)


# ---------------------------------------------------------------------------- conservation

@pytest.mark.parametrize("dim", [2, 3])
def test_perfectly_rough_elastic_conserves_energy_and_momentum(dim):
    state = rough_state(dim, 200, seed=9, eta=0.3 if dim == 2 else 0.2)
    sim = edmd.Simulation(state, restitution=1.0, roughness=R.ConstantRoughness(1.0))
    inertia = sim.moments_of_inertia

    def energy(s):
        w = s.angular_velocities
        return (s.state.kinetic_energy + 0.5 * np.sum(inertia * np.sum(w * w, axis=1)))

    e0, p0 = energy(sim), sim.state.momentum
    sim.run(collisions=20_000)
    assert energy(sim) == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(sim.state.momentum, p0, atol=1e-11)
    assert abs(sim.dissipated_energy) < 1e-12 * e0
    # and energy does flow between translation and rotation
    f = 1 if dim == 2 else 3
    assert sim.rotational_temperature == pytest.approx(
        2 * 0.5 * np.sum(inertia * np.sum(sim.angular_velocities**2, axis=1)) / (f * sim.n))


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
    scaled = edmd.Simulation(state, restitution=0.8, roughness=0.4,
                             rescale_every=50).run(collisions=300)
    assert scaled.counters.rescales > 0 and scaled.velocity_scale != 1.0
    assert scaled.time == pytest.approx(plain.time, rel=1e-6)
    np.testing.assert_allclose(scaled.angular_velocities, plain.angular_velocities,
                               rtol=1e-6, atol=1e-8)
    assert scaled.rotational_temperature == pytest.approx(plain.rotational_temperature,
                                                          rel=1e-6)


def test_resort_moves_the_spins_with_their_particles():
    state = rough_state(2, 200, seed=12)
    a = edmd.Simulation(state, restitution=0.9, roughness=0.5).run(collisions=4000)
    b = edmd.Simulation(state, restitution=0.9, roughness=0.5,
                        resort_every=700).run(collisions=4000)
    np.testing.assert_allclose(b.angular_velocities, a.angular_velocities, rtol=1e-9,
                               atol=1e-9)


# ---------------------------------------------------------------------------- API and files

def test_read_outs_are_true_units_in_the_users_order():
    state = rough_state(3, 40, seed=2)
    sim = edmd.Simulation(state, roughness=R.ConstantRoughness(0.5, inertia=0.3))
    np.testing.assert_array_equal(sim.angular_velocities, state.angular_velocities)
    np.testing.assert_allclose(sim.moments_of_inertia,
                               0.3 * state.masses * (0.5 * state.diameters) ** 2)
    w = state.angular_velocities
    assert sim.rotational_temperature == pytest.approx(
        np.sum(sim.moments_of_inertia * np.sum(w * w, axis=1)) / (3 * 40))
    assert sim.translational_temperature == pytest.approx(state.temperature)
    # a copy: writing to it does not touch the run
    sim.angular_velocities[:] = 0.0
    assert sim.rotational_temperature > 0
    np.testing.assert_array_equal(sim.state.angular_velocities, state.angular_velocities)


@pytest.mark.parametrize("dim", [2, 3])
def test_checkpoint_resumes_a_rough_run_bit_for_bit(dim, tmp_path):
    state = rough_state(dim, 80, seed=31)
    kw = dict(restitution=0.9, roughness=R.ConstantRoughness(0.6, inertia=0.35),
              rescale_every=400)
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

    for change, match in ((lost_rows, "spin"), (nan_spin, "not finite"),
                          (xy_spin_in_2d, "z component"), (other_beta, "roughness"),
                          (bad_kind, "roughness kind")):
        _rewrite(path, tmp_path / "bad.npz", change)
        with pytest.raises(CheckpointError, match=match):
            edmd.Simulation.load(tmp_path / "bad.npz")
