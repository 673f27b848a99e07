"""Transport coefficients: the engine's Einstein–Helfand moments against a brute-force
accumulation through the public API, the estimator against a process of known spread, and
the elastic hard-sphere fluid against Enskog's viscosity and conductivity."""

import numpy as np
import pytest

import edmd
from edmd.analysis import structure as S
from edmd.analysis import theory, transport
from edmd.errors import InvalidParameterError
from edmd.observe import Every, HelfandLog

from conftest import engine_arrays


def _state(dim, n=30, eta=0.15, seed=4, drift=True):
    """A small polydisperse, mixed-mass start that moves as a whole (so that the
    centre-of-mass frame matters)."""
    st = edmd.State.random(
        n=n,
        dim=dim,
        packing_fraction=eta,
        seed=seed,
        diameters=np.where(np.arange(n) % 3 == 0, 1.2, 1.0),
    )
    rng = np.random.default_rng(seed)
    masses = rng.uniform(0.5, 2.0, n)
    velocities = st.velocities + (0.3 if drift else 0.0)
    return edmd.State(st.positions, velocities, st.box, st.diameters, masses)


def _brute_force_moments(sim, collisions):
    """The Helfand moments accumulated in Python from snapshots one collision apart, in the
    centre-of-mass frame directly: between collisions Σ m c c and Σ ½ m c² c times the flight
    time; at a collision the pair's Δp ⊗ r and ½ (ΔE₁ − ΔE₂) r, r the contact separation."""
    st = sim.state
    m, box = st.masses, st.box
    u = st.momentum / m.sum()
    stress = np.zeros((st.dim, st.dim))
    heat = np.zeros(st.dim)
    t0 = sim.time
    for _ in range(collisions):
        c = st.velocities - u
        sim.run(collisions=1)
        new = sim.state
        dt = sim.time - t0
        stress += np.einsum("i,ia,ib->ab", m, c, c) * dt
        energy = 0.5 * m * np.einsum("ia,ia->i", c, c)
        heat += (energy @ c) * dt
        c_new = new.velocities - u
        i, j = np.flatnonzero(np.any(c_new != c, axis=1))
        r = new.positions[i] - new.positions[j]
        r -= box * np.round(r / box)
        dp = m[i] * (c_new[i] - c[i])
        de_i = 0.5 * m[i] * (c_new[i] @ c_new[i] - c[i] @ c[i])
        de_j = 0.5 * m[j] * (c_new[j] @ c_new[j] - c[j] @ c[j])
        stress += np.outer(dp, r)
        heat += 0.5 * (de_i - de_j) * r
        st, t0 = new, sim.time
    return stress, heat


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [1.0, 0.8])
def test_moments_match_brute_force(dim, eps):
    sim = edmd.Simulation(_state(dim), restitution=eps, transport=True)
    start = sim.helfand
    assert np.all(start.stress == 0) and np.all(start.heat == 0)
    stress, heat = _brute_force_moments(sim, 300)
    now = sim.helfand
    scale = np.abs(stress).max()
    assert np.allclose(now.stress, stress, rtol=0, atol=1e-9 * scale)
    assert np.allclose(now.heat, heat, rtol=0, atol=1e-9 * np.abs(heat).max())
    # a read-out between collisions adds the flight since the last one, and changes nothing
    sim.run(time=0.01)
    later = sim.helfand
    assert later.time == sim.time and not np.array_equal(later.stress, now.stress)


@pytest.mark.parametrize("dim", [2, 3])
def test_collisional_trace_is_the_virial(dim):
    sim = edmd.Simulation(
        edmd.State.random(n=200, dim=dim, packing_fraction=0.3, seed=2), transport=True
    )
    sim.run(collisions=5000)
    from edmd.engine import transport as tr

    coll = engine_arrays(sim)["flux"][tr.COLL : tr.COLL + 9].reshape(3, 3)
    assert np.trace(coll) == pytest.approx(sim.virial_sum, rel=1e-12)
    # kinetic part: ∫ tr Σ m c c dt = 2 E_kin t for an elastic gas at rest as a whole
    kinetic = np.trace(sim.helfand.stress) - np.trace(coll)
    assert kinetic == pytest.approx(sim.dim * sim.n * sim.state.temperature * sim.time, rel=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
def test_tracking_leaves_the_trajectory_alone(dim):
    st = edmd.State.random(n=300, dim=dim, packing_fraction=0.25, seed=5)
    a = edmd.Simulation(st, restitution=0.9)
    b = edmd.Simulation(st, restitution=0.9, transport=True)
    a.run(collisions=4000)
    b.run(collisions=4000)
    assert np.array_equal(a.state.positions, b.state.positions)
    assert np.array_equal(a.velocities, b.velocities)


def test_resume_is_exact(tmp_path):
    st = _state(3, n=60)
    whole = edmd.Simulation(st, transport=True)
    whole.run(collisions=3000)
    part = edmd.Simulation(st, transport=True)
    part.run(collisions=1200)
    part.save(tmp_path / "c.npz")
    resumed = edmd.Simulation.load(tmp_path / "c.npz")
    assert resumed.transport
    resumed.run(collisions=1800)
    assert np.array_equal(resumed.helfand.stress, whole.helfand.stress)
    assert np.array_equal(resumed.helfand.heat, whole.helfand.heat)
    # a run without tracking stores no integrals and loads without them
    plain = edmd.Simulation(st)
    plain.save(tmp_path / "p.npz")
    assert not edmd.Simulation.load(tmp_path / "p.npz").transport


def test_refusals():
    st = edmd.State.random(n=50, dim=2, packing_fraction=0.2, seed=1)
    with pytest.raises(InvalidParameterError, match="transport=True"):
        sim = edmd.Simulation(st)
        _ = sim.helfand
    with pytest.raises(InvalidParameterError, match="rescale_every"):
        edmd.Simulation(st, transport=True, rescale_every=100)
    with pytest.raises(InvalidParameterError, match="driving"):
        edmd.Simulation(st, transport=True, driving=edmd.WhiteNoise(1.0, 1.0))
    walled = edmd.State.random(n=50, dim=2, packing_fraction=0.2, seed=1, walls="y")
    with pytest.raises(InvalidParameterError, match="walls"):
        edmd.Simulation(walled, transport=True, boundaries={"y": edmd.Wall()})
    with pytest.raises(InvalidParameterError, match="roughness"):
        edmd.Simulation(st, transport=True, roughness=edmd.ConstantRoughness(0.5))
    with pytest.raises(InvalidParameterError, match="True or False"):
        edmd.Simulation(st, transport="yes")


def test_estimator_recovers_a_known_spread():
    """Moments that are random walks of known spread rate give back η and λ within errors."""
    rng = np.random.default_rng(0)
    m, dt, volume, temp, eta, lam = 40000, 0.1, 50.0, 2.0, 0.7, 1.9
    step_a = np.sqrt(2 * volume * temp * eta * dt)
    step_b = np.sqrt(2 * volume * temp**2 * lam * dt)
    a = np.zeros((m, 3, 3))
    off = np.cumsum(rng.normal(0, step_a, (m, 3)), axis=0)
    a[:, 0, 1], a[:, 0, 2], a[:, 1, 2] = off.T
    a += np.transpose(a, (0, 2, 1))
    # normal stresses: make both traceless combinations walks of the same rate
    n1, n2 = np.cumsum(rng.normal(0, step_a, (m, 2)), axis=0).T
    a[:, 0, 0], a[:, 1, 1] = n1 + n2 / np.sqrt(3), -n1 + n2 / np.sqrt(3)
    a[:, 2, 2] = -2 * n2 / np.sqrt(3)
    b = np.cumsum(rng.normal(0, step_b, (m, 3)), axis=0)
    r = transport.transport_coefficients(
        np.arange(m) * dt, a, b, volume, temp, blocks=10, fit_range=(1.0, 5.0)
    )
    assert abs(r.viscosity - eta) < 4 * r.viscosity_err
    assert abs(r.conductivity - lam) < 4 * r.conductivity_err
    assert r.viscosity_err < 0.05 * eta
    r.plot()
    assert r.to_dict()["blocks"] == 10


def test_estimator_checks_its_input():
    t = np.arange(400) * 0.5
    a, b = np.zeros((400, 2, 2)), np.zeros((400, 2))
    with pytest.raises(InvalidParameterError, match="equally spaced"):
        transport.transport_coefficients(t**2, a, b, 1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="shape"):
        transport.transport_coefficients(t, a[:, :1], b, 1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="too few"):
        transport.transport_coefficients(t[:50], a[:50], b[:50], 1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="fit_range"):
        transport.transport_coefficients(t, a, b, 1.0, 1.0, fit_range=(5.0, 2.0))


def test_enskog_values():
    # the dilute limit is Chapman–Enskog's with the higher Sonine corrections
    assert theory.enskog_shear_viscosity(1e-9) == pytest.approx(1.016 * 5 / 16 / np.sqrt(np.pi))
    assert theory.enskog_thermal_conductivity(1e-9) == pytest.approx(
        1.025 * 75 / 64 / np.sqrt(np.pi)
    )
    # η = 0.1: χ = 0.95/0.9³, y = 0.4 (hand evaluation of the bracket)
    chi = 0.95 / 0.9**3
    assert theory.enskog_shear_viscosity(0.1, temperature=4.0) == pytest.approx(
        2 * 1.016 * 5 / 16 / np.sqrt(np.pi) * (1 / chi + 0.32 + 0.7614 * 0.16 * chi)
    )
    # disks: Gass's dilute values with his Sonine corrections, 1.022 (1/2)/√π and 1.029 · 2/√π
    assert theory.enskog_shear_viscosity(1e-9, dim=2) == pytest.approx(1.022 / 2 / np.sqrt(np.pi))
    assert theory.enskog_thermal_conductivity(1e-9, dim=2) == pytest.approx(
        1.029 * 2 / np.sqrt(np.pi)
    )
    with pytest.raises(InvalidParameterError, match="dimension"):
        theory.enskog_shear_viscosity(0.1, dim=4)


def _measure(n, run_time, seed, fit_range, dim=3, warm_up=20.0, sample_every=0.1):
    """An elastic gas at η = 0.1: the transport result and Enskog's two values at its T."""
    st = edmd.State.random(n=n, dim=dim, packing_fraction=0.1, seed=seed)
    sim = edmd.Simulation(st, transport=True)
    sim.run(time=warm_up)
    log = HelfandLog(Every(time=sample_every))
    sim.attach(log)
    sim.run(time=run_time)
    r = transport.from_log(log, fit_range=fit_range)
    return (
        r,
        theory.enskog_shear_viscosity(0.1, r.temperature, dim=dim),
        theory.enskog_thermal_conductivity(0.1, r.temperature, dim=dim),
    )


#: Mean free time of the disks at η = 0.1, T = 1 (1.877): the 2D runs forget their start for 30
#: of them, sample every 0.2 and fit the spreads between lags of ``lags`` of them.
_TAU_2D = theory.mean_free_time(0.1, 1.0, dim=2)


def _measure_disks(n, run_time, seed, lags):
    return _measure(
        n,
        run_time,
        seed,
        (lags[0] * _TAU_2D, lags[1] * _TAU_2D),
        dim=2,
        warm_up=30 * _TAU_2D,
        sample_every=0.2 * _TAU_2D,
    )


def _assert_near_enskog(r, visc, cond, *, within, sigmas=None, max_error=None):
    """Viscosity and conductivity of ``r`` within the fraction ``within`` of Enskog's
    ``visc``/``cond``, and (if given) within ``sigmas`` standard errors of them and with an
    error below ``max_error`` of the value."""
    for name, value, err, theory_value in (
        ("viscosity", r.viscosity, r.viscosity_err, visc),
        ("conductivity", r.conductivity, r.conductivity_err, cond),
    ):
        assert abs(value / theory_value - 1) < within, (name, value, theory_value)
        if sigmas is not None:
            assert abs(value - theory_value) < sigmas * err, (name, value, err, theory_value)
        if max_error is not None:
            assert err < max_error * theory_value, (name, err, theory_value)


def test_hard_spheres_near_enskog_quick():
    """A short run (≈ 4 × 10⁵ collisions): Enskog within 4 standard errors and 20 %."""
    r, visc, cond = _measure(128, 3000.0, 1, (2.0, 6.0))
    _assert_near_enskog(r, visc, cond, within=0.2, max_error=0.1)


@pytest.mark.slow
def test_hard_spheres_at_enskog():
    """η = 0.1, N = 250, 4.4 × 10⁶ collisions: viscosity and conductivity within 5 % of
    Enskog (Alder, Gass & Wainwright 1970 find agreement at this density) and within 4
    standard errors. Measured (16 blocks): η/η_E = 1.032 ± 0.011, λ/λ_E = 0.974 ± 0.019 with
    this seed; 0.998 ± 0.016 and 0.971 ± 0.025 with seed 3."""
    r, visc, cond = _measure(250, 20000.0, 1, (4.0, 12.0))
    _assert_near_enskog(r, visc, cond, within=0.05, sigmas=4)


def test_hard_disks_near_enskog_quick():
    """Disks, N = 200, 5 × 10⁵ collisions, fit lags 4–12 mean free times: Enskog (Gass) within
    20 %, errors below 10 %. Measured: η/η_E = 1.053 ± 0.049, λ/λ_E = 1.018 ± 0.057. (Lags this
    short leave λ a few per cent low, see the slow test; the check is loose enough for it.)"""
    r, visc, cond = _measure_disks(200, 10000.0, 1, (4, 12))
    _assert_near_enskog(r, visc, cond, within=0.2, max_error=0.1)


@pytest.mark.slow
def test_hard_disks_at_enskog():
    """Disks at η = 0.1, N = 256, 1.0 × 10⁷ collisions (80 000 mean free times), fit lags 10–30
    mean free times: viscosity and conductivity within 5 % of Enskog (Gass 1971) and within 4
    standard errors. Measured (16 blocks): η/η_E = 1.008 ± 0.020, λ/λ_E = 1.018 ± 0.019 with
    this seed; 1.025 ± 0.021 and 0.990 ± 0.016 with seed 3.

    Expected departures. (a) The 2D long-time tails: the flux correlations decay as 1/t, so the
    coefficients grow as the logarithm of the time window, by about η/π ≈ 3 % per e-fold at
    this density (our estimate: the mode-coupling tail of the dilute gas, whose kinematic
    viscosity equals its self-diffusion), but a periodic box cuts the tails off after a sound
    crossing (≈ 14 mean free times here). Lags 20–60 and 40–120 gave 0.986 ± 0.023 and
    0.986 ± 0.032 (η), 1.015 ± 0.030 and 1.000 ± 0.042 (λ): no creep within the errors.
    (b) Short lags: at 4–12 mean free times the heat flux has not decorrelated and λ comes out
    low (0.967 ± 0.012, seed 3: 0.937 ± 0.008); the viscosity is fine there (0.998 ± 0.012)."""
    r, visc, cond = _measure_disks(256, 150000.0, 1, (10, 30))
    _assert_near_enskog(r, visc, cond, within=0.05, sigmas=4)


# ----------------------------------------------------------------------------------------------
# Self-diffusion, elastic and in the homogeneous cooling state
# ----------------------------------------------------------------------------------------------


def _msd_per_collision(dim, eta, eps, n, per_particle, seed):
    """d⟨Δr²⟩/dc and its block error: ``per_particle`` collisions per particle after 20 of
    warm-up, snapshots every half collision per particle, the fit over c = 5–25 (8 blocks).
    Collisions per particle are the clock, so the cooling run needs only its rescalings."""
    model = {} if eps == 1.0 else {"restitution": eps, "rescale_every": 20 * n}
    sim = edmd.Simulation(edmd.State.random(n, dim, packing_fraction=eta, seed=seed), **model)
    sim.run(collisions=10 * n)
    c0 = sim.collisions
    snaps, clock = [], []
    for k in range(2 * per_particle + 1):
        if k:
            sim.run(collisions=n // 4)
        snaps.append(sim.state.unwrapped_positions)
        clock.append(2 * (sim.collisions - c0) / n)
    fit = S.diffusion_coefficient(np.array(snaps), np.array(clock), t_min=5, t_max=25, blocks=8)
    return 2 * dim * fit.D, 2 * dim * fit.D_err


def _assert_self_diffusion(dim, eta, eps, n, per_particle, seed, enskog_within, hcs_within):
    """The elastic gas's MSD growth per collision within ``enskog_within`` of Enskog's first
    approximation, and the cooling gas's over the elastic one's at 4/(1 + ε)²
    (:func:`theory.hcs_self_diffusion`) within 3 standard errors plus ``hcs_within``."""
    elastic, elastic_err = _msd_per_collision(dim, eta, 1.0, n, per_particle, seed)
    cooling, cooling_err = _msd_per_collision(dim, eta, eps, n, per_particle, seed)
    enskog = theory.msd_per_collision(1.0, eta, dim=dim)
    ratio = cooling / elastic
    ratio_err = ratio * np.hypot(elastic_err / elastic, cooling_err / cooling)
    expected = theory.msd_per_collision(eps, eta, dim=dim) / enskog
    print(
        f"\n{dim}D eta={eta} N={n}: elastic/Enskog {elastic / enskog:.4f} ± "
        f"{elastic_err / enskog:.4f}; eps={eps}: cooling/elastic {ratio:.4f} ± {ratio_err:.4f} "
        f"(4/(1+eps)^2 = {expected:.4f})"
    )
    assert abs(elastic / enskog - 1) < enskog_within
    assert abs(ratio - expected) < 3 * ratio_err + hcs_within * expected


def test_self_diffusion_in_the_cooling_state_quick():
    """Spheres at η = 0.05, N = 800 (L = 20σ, under half the critical length at ε = 0.8), 300
    collisions per particle each: the elastic gas within 7 % of Enskog and the cooling gas
    faster by 4/(1 + ε)² = 1.235 within 3σ. Measured: elastic/Enskog 1.055 ± 0.009,
    cooling/elastic 1.216 ± 0.019."""
    _assert_self_diffusion(3, 0.05, 0.8, 800, 300, 1, 0.07, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("dim", "eps", "n", "seed"),
    [(3, 0.8, 800, 2), (2, 0.9, 250, 2)],
)
def test_self_diffusion_in_the_cooling_state(dim, eps, n, seed):
    """η = 0.05 below half the critical length (spheres N = 800, L = 20σ, ε = 0.8; disks
    N = 250, L = 63σ, ε = 0.9), 1000 (3D) or 2000 (2D) collisions per particle each. Measured
    (seeds 2 and 3): spheres elastic/Enskog 1.038 ± 0.004 and 1.030 ± 0.006, cooling over
    elastic 1.235 ± 0.007 and 1.254 ± 0.009 against 1.235; disks elastic/Enskog 1.037 ± 0.011
    and 1.040 ± 0.013, cooling over elastic 1.111 ± 0.020 and 1.124 ± 0.018 against 1.108.
    The elastic gas sits 3–4 % above Enskog's first approximation at this density (higher
    Sonine orders and correlated collisions; at η = 0.1, 8 %), and the cooling gas keeps that
    offset: their ratio is the Maxwellian theory's within 1–1.5 %."""
    _assert_self_diffusion(dim, 0.05, eps, n, 1000 if dim == 3 else 2000, seed, 0.05, 0.015)
