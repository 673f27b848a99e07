"""The shear viscosity of the homogeneous cooling state: the stress relaxation rate of
kinetic theory against the collision rule, the Green–Kubo estimator against a process of
known correlation, and the Boltzmann equation (DSMC) and the engine against Brey, Dufty, Kim &
Santos's η = p/(ν_η − ζ/2)."""

import numpy as np
import pytest

import edmd
from edmd import dsmc
from edmd.analysis import theory, transport
from edmd.errors import InvalidParameterError
from edmd.moments import kinetic_heat_flux, kinetic_shear_stress


def _rate_from_the_rule(dim, eps, shear=0.2, pairs=2_000_000, seed=1):
    """−d⟨c_x c_y⟩/dc over ⟨c_x c_y⟩ for a sheared Gaussian, from the smooth collision rule
    v₁' = v₁ − ((1 + ε)/2)(g·n) n averaged over colliding pairs (rate ∝ |g·n|), written out
    here in NumPy: each collision changes Σ c_x c_y of its pair, and c = 2C/N."""
    rng = np.random.default_rng(seed)
    v1, v2 = rng.standard_normal((2, pairs, dim))
    v1[:, 0] += shear * v1[:, 1]
    v2[:, 0] += shear * v2[:, 1]
    g = v1 - v2
    n = rng.standard_normal((pairs, dim))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    gn = np.sum(g * n, axis=1)
    n[gn > 0] *= -1  # the approaching side
    gn = -np.abs(gn)
    kick = (0.5 * (1.0 + eps) * gn)[:, None] * n
    u1, u2 = v1 - kick, v2 + kick
    change = u1[:, 0] * u1[:, 1] + u2[:, 0] * u2[:, 1] - v1[:, 0] * v1[:, 1] - v2[:, 0] * v2[:, 1]
    weight = np.abs(gn)  # uniform n, weighted by |g·n|: the collision rate
    return -np.sum(weight * change) / np.sum(weight) / 2.0 / shear


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [1.0, 0.5, 0.0])
def test_stress_relaxation_rate_is_the_collision_rules_average(dim, eps):
    """(3/(d(d + 2)))(1 − ε + 2d/3)(1 + ε) per collision: 0.8 for elastic spheres, 1 for
    elastic disks (the statistical error of the average is about 0.3 %)."""
    assert _rate_from_the_rule(dim, eps) == pytest.approx(
        theory.stress_relaxation_rate_per_collision(eps, dim), rel=0.012
    )


def _linear_rates(dim, eps, pairs=2_000_000, repeats=3, seed=5):
    """The rule's linear response per Maxwellian collision: {flux: (ν, dν/da2, its error)}.
    Pairs from a Maxwellian weighted by 1 + k (h(c₁) + h(c₂)) carry the flux k ⟨h²⟩ (h =
    c_x c_y, variance 1, or the heat flux c_x (c²/2 − (d + 2)/2), variance (d + 2)/2); to first
    order in k the flux changes per collision by k E[|g·n| Δh (h₁ + h₂)]/E[|g·n|] (the
    Maxwellian part changes no flux), and per collision per particle by half that. About a
    state f_M (1 + a2 S₂) the weight h₁ + h₂ becomes h₁ (1 + a2 S₂(c₂)) + h₂ (1 + a2 S₂(c₁)),
    so the a2 term of the rate is the same average with h₁ S₂(c₂) + h₂ S₂(c₁); its error is
    the spread over the ``repeats``."""
    rng = np.random.default_rng(seed)

    def sonine2(c):
        x = 0.5 * np.sum(c * c, axis=1)
        return 0.5 * x * x - 0.5 * (dim + 2) * x + dim * (dim + 2) / 8.0

    fluxes = {
        "stress": (lambda c: c[:, 0] * c[:, 1], 1.0),
        "heat": (
            lambda c: c[:, 0] * (0.5 * np.sum(c * c, axis=1) - 0.5 * (dim + 2)),
            0.5 * (dim + 2),
        ),
    }
    sums = {key: np.zeros((repeats, 2)) for key in fluxes}
    rate = np.zeros(repeats)
    for r in range(repeats):
        v1, v2 = rng.standard_normal((2, pairs, dim))
        n = rng.standard_normal((pairs, dim))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        gn = np.sum((v1 - v2) * n, axis=1)
        n[gn > 0] *= -1
        gn = -np.abs(gn)
        kick = (0.5 * (1.0 + eps) * gn)[:, None] * n
        u1, u2 = v1 - kick, v2 + kick
        s1, s2 = sonine2(v1), sonine2(v2)
        for key, (h, _) in fluxes.items():
            change = np.abs(gn) * (h(u1) + h(u2) - h(v1) - h(v2))
            sums[key][r] = (
                np.sum(change * (h(v1) + h(v2))),
                np.sum(change * (h(v1) * s2 + h(v2) * s1)),
            )
        rate[r] = np.sum(np.abs(gn))
    out = {}
    for key, (_, var) in fluxes.items():
        per_repeat = -sums[key] / rate[:, None] / 2.0 / var
        total = -sums[key].sum(axis=0) / rate.sum() / 2.0 / var
        out[key] = (total[0], total[1], per_repeat[:, 1].std(ddof=1) / np.sqrt(repeats))
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [1.0, 0.8, 0.3])
def test_heat_flux_relaxation_rate_is_the_collision_rules_linear_response(dim, eps):
    """ν_κ = (4/(d+2))((1 + ε)/d)((d − 1)/2 + (3/16)(d + 8)(1 − ε)) and ν_η, both to 1 %."""
    rates = _linear_rates(dim, eps)
    assert rates["heat"][0] == pytest.approx(
        theory.heat_flux_relaxation_rate_per_collision(eps, dim), rel=0.01
    )
    assert rates["stress"][0] == pytest.approx(
        theory.stress_relaxation_rate_per_collision(eps, dim), rel=0.01
    )


def _a2_coefficient(rate, eps, dim):
    """d/da2 of a rate per Maxwellian collision (per collision times 1 − a2/16; linear)."""
    a2 = 0.01
    return (float(rate(eps, dim, a2)) * (1 - a2 / 16) - float(rate(eps, dim))) / a2


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_relaxation_rates_a2_terms_are_the_rules_linear_response(dim):
    """The a2 terms of ν_η (× (1 − a2/32)) and ν_κ (+ (4 + 5d − 3(4 − d)ε) a2/512 in the
    bracket): the first is Garzó & Dufty's in 3D and holds in 2D as well, the second their 3D
    (19 − 3ε)/1024 c* and its d-dimensional form. 4 × 10⁷ pairs at ε = 0.6 measure each
    coefficient to about 13 % (heat) and 7 % (stress): 4σ. Measured earlier with 4 × 10⁷ pairs
    at ε = 1, 0.8, 0.6: 3D stress −0.0256, −0.0250, −0.0240 (theory −ν_η/32 = −0.0250, −0.0248,
    −0.0240), heat 0.0170, 0.0156, 0.0140 (0.0167, 0.0156, 0.0143); 2D stress −0.0316, −0.0337,
    −0.0346 (−0.0313, −0.0323, −0.0325), heat 0.0153, 0.0163, 0.0167 (0.0156, 0.0162,
    0.0163)."""
    eps = 0.6
    rates = _linear_rates(dim, eps, pairs=4_000_000, repeats=10, seed=11)
    for key, rule in (
        ("stress", theory.stress_relaxation_rate_per_collision),
        ("heat", theory.heat_flux_relaxation_rate_per_collision),
    ):
        _, coefficient, err = rates[key]
        expected = _a2_coefficient(rule, eps, dim)
        assert abs(coefficient - expected) < 4 * err
        assert 4 * err < abs(expected)  # the check can tell the term from none


def test_viscosity_ratio_limits():
    assert theory.hcs_viscosity_ratio(1.0, 3) == pytest.approx(1.0)
    assert theory.hcs_viscosity_ratio(0.8, 3) == pytest.approx(1 / (0.99 - 0.075))
    assert theory.hcs_viscosity_ratio(0.8, 2) == pytest.approx(1 / (1.035 - 0.09))
    assert np.all(np.diff(theory.hcs_viscosity_ratio(np.array([1.0, 0.9, 0.7, 0.5]), 3)) > 0)


@pytest.mark.parametrize("eps", [0.9, 0.8, 0.6, 0.4])
def test_first_sonine_ratios_are_brey_et_al_in_3d(eps):
    """3D, written out in Brey, Dufty, Kim & Santos's (1998) units ν_0 = p/η_0 with their c* =
    2 a2 (van Noije & Ernst's a2): ζ* = (5/12)(1 − ε²)(1 + 3c*/32), ν_η* = (1 − (1 − ε)²/4)
    (1 − c*/64), ν_κ* = ((1 + ε)/3)(1 + 33(1 − ε)/16 + (19 − 3ε) c*/1024), η* = 1/(ν_η* −
    ζ*/2), κ* = (2/3)(1 + c*)/(ν_κ* − 2ζ*) (Garzó & Dufty, Phys. Rev. E 59, 5895 (1999), at
    zero density)."""
    a2 = float(theory.sonine_a2_van_noije_ernst(eps, 3))
    c = 2 * a2
    zeta = 5 / 12 * (1 - eps**2) * (1 + 3 * c / 32)
    nu_eta = (1 - (1 - eps) ** 2 / 4) * (1 - c / 64)
    nu_kappa = (1 + eps) / 3 * (1 + 33 * (1 - eps) / 16 + (19 - 3 * eps) * c / 1024)
    assert theory.hcs_viscosity_ratio(eps, 3, a2) == pytest.approx(1 / (nu_eta - zeta / 2))
    assert theory.hcs_thermal_conductivity_ratio(eps, 3, a2) == pytest.approx(
        2 / 3 * (1 + c) / (nu_kappa - 2 * zeta)
    )
    # a2 = 0 is the Maxwellian form; the elastic gas is 1 in both dimensions
    maxwellian = (1 + eps) / 3 * (1 + 33 * (1 - eps) / 16) - 2 * 5 / 12 * (1 - eps**2)
    assert theory.hcs_thermal_conductivity_ratio(eps, 3) == pytest.approx(2 / 3 / maxwellian)
    for dim in (2, 3):
        assert theory.hcs_thermal_conductivity_ratio(1.0, dim) == pytest.approx(1.0)


def test_green_kubo_of_a_known_correlation():
    """An AR(1) series x_{k+1} = a x_k + √(1 − a²) ξ has C(τ) = a^(τ/h): the trapezoidal
    integral of e^(−λ τ) C(τ) is h (1 + r)/(2 (1 − r)), r = a e^(−λ h); the error bar covers
    the truth."""
    rng = np.random.default_rng(3)
    a, h, steps, k = 0.9, 0.1, 200_000, 3
    x = np.empty((steps, k))
    x[0] = rng.standard_normal(k)
    noise = rng.standard_normal((steps, k)) * np.sqrt(1 - a * a)
    for s in range(1, steps):
        x[s] = a * x[s - 1] + noise[s]
    for decay in (0.0, 0.5):
        gk = transport.green_kubo(x, h, max_lag=15.0, decay=decay, blocks=10)
        r = a * np.exp(-decay * h)
        exact = h * (1 + r) / (2 * (1 - r))
        assert abs(gk.integral - exact) < 4 * gk.integral_err
        assert gk.integral_err < 0.05 * exact
        assert gk.correlation[0] == pytest.approx(1.0, rel=0.02)
    # replicas are the blocks
    gk = transport.green_kubo(x.reshape(4, -1, k), h, max_lag=15.0)
    assert gk.blocks == 4 and abs(gk.integral - h * 1.9 / 0.2) < 4 * gk.integral_err
    with pytest.raises(InvalidParameterError, match="at least 4 max_lag"):
        transport.green_kubo(x[:500], h, max_lag=15.0)
    with pytest.raises(InvalidParameterError, match="step > 0"):
        transport.green_kubo(x, -1.0, max_lag=1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_dsmc_fluxes_are_the_moments_definitions(dim):
    run = dsmc.homogeneous(400, dim, 0.9, collisions_per_particle=2, stress_every=0.5, seed=2)
    k = 5 if dim == 3 else 2
    assert run.stress.shape == (5, k) and run.stress_step == pytest.approx(0.5)
    assert run.heat_flux.shape == (5, dim)
    rng = np.random.default_rng(2)
    v = rng.standard_normal((400, dim))
    v -= v.mean(axis=0)
    # the first row is of the start, which the run draws the same way
    assert run.stress[0] == pytest.approx(kinetic_shear_stress(v), abs=1e-12)
    assert run.heat_flux[0] == pytest.approx(kinetic_heat_flux(v), abs=1e-12)
    # scale-free down to a long-cooled gas's speeds (T ~ 1e-230)
    tiny = 1e-115 * v
    assert kinetic_shear_stress(tiny) == pytest.approx(kinetic_shear_stress(v), rel=1e-12)
    assert kinetic_heat_flux(tiny) == pytest.approx(kinetic_heat_flux(v), rel=1e-12)
    with pytest.raises(InvalidParameterError, match="stress_every must divide"):
        dsmc.homogeneous(100, 2, 0.9, collisions_per_particle=1, stress_every=0.3)


#: The heat flux's integral is taken to 16 collisions per particle: weighted by e^(+ζτ/2) its
#: correlation decays at only ν_κ − 2ζ (0.35 per collision at ε = 0.6), and even the elastic
#: gas's (ν_κ = 0.53) is 1.5–3 % short at 8 (3D 4.698, 4.793, 4.806, 4.820 ± 0.03–0.05 at
#: max_lag 8, 12, 16, 24; DSMC, 6 runs of 2000 spheres).
HEAT_FLUX_MAX_LAG = 16.0

#: The higher-Sonine factors of the dilute elastic gas's conductivity (theory._ENSKOG).
CONDUCTIVITY_SONINE = {3: 1.025, 2: 1.029}


def _dsmc_green_kubo(dim, eps, n, cpp, seed):
    """{"viscosity": (N ∫ C, error), "conductivity": (...)} of one DSMC run: the stress weighted
    by e^(−ζτ/2), the heat flux by e^(+ζτ/2), ζ with DSMC's a2 for the heat flux (its
    integral moves by 2/(ν_κ − 2ζ) ≈ 6 per unit relative error of ζ)."""
    run = dsmc.homogeneous(
        n, dim, eps, collisions_per_particle=cpp, sample_every=10, stress_every=0.1, seed=seed
    )
    start = int(round(20 / run.stress_step))  # the scaling state set in
    zeta = theory.haff_cooling_rate_per_collision(eps, dim)
    a2 = 0.0 if eps == 1.0 else float(theory.sonine_a2_dsmc(eps, dim))
    zeta_a2 = theory.haff_cooling_rate_per_collision(eps, dim, a2)
    stress = transport.green_kubo(
        run.stress[start:], run.stress_step, max_lag=8.0, decay=zeta / 2, blocks=10
    )
    heat = transport.green_kubo(
        run.heat_flux[start:],
        run.stress_step,
        max_lag=HEAT_FLUX_MAX_LAG,
        decay=-zeta_a2 / 2,
        blocks=10,
    )
    return {
        "viscosity": (n * stress.integral, n * stress.integral_err),
        "conductivity": (n * heat.integral, n * heat.integral_err),
    }


def _conductivity_green_kubo(eps, dim, sonine=True):
    """The first-Sonine N ∫ C of the heat flux in collisions per particle, (d + 2)/2/ν_κ(1)
    times the elastic gas's higher-Sonine factor and theory's κ ratio with DSMC's a2 (times
    the collision frequency's 1 − a2/16)."""
    a2 = 0.0 if eps == 1.0 else float(theory.sonine_a2_dsmc(eps, dim))
    elastic = 0.5 * (dim + 2) / theory.heat_flux_relaxation_rate_per_collision(1.0, dim)
    factor = CONDUCTIVITY_SONINE[dim] if sonine else 1.0
    ratio = theory.hcs_thermal_conductivity_ratio(eps, dim, a2) * (1 - a2 / 16)
    return float(factor * elastic * ratio)


@pytest.mark.parametrize("dim", [2, 3])
def test_dsmc_viscosity_quick(dim):
    """A short DSMC run (500 particles, 5000 collisions each, errors 3–6 %): N ∫ C = η ω/p
    within 4 standard errors of the first-Sonine 1/ν_η for the elastic gas and of the cooling
    gas's at ε = 0.7. The cooling gas lies only 9 % (2D) or 15 % (3D) above the elastic one,
    so this catches a wrong clock, normalisation or sign of the weight; the slow tests tell
    the cooling state's value apart. The elastic gas's heat flux likewise (error about 5 %)."""
    for eps in (1.0, 0.7):
        value, err = _dsmc_green_kubo(dim, eps, 500, 5000, 1)["viscosity"]
        nu = theory.stress_relaxation_rate_per_collision(1.0, dim)
        expected = theory.hcs_viscosity_ratio(eps, dim) / nu
        assert abs(value - expected) < 4 * err
        assert err < 0.07 * value
    value, err = _dsmc_green_kubo(dim, 1.0, 500, 5000, 2)["conductivity"]
    assert abs(value - _conductivity_green_kubo(1.0, dim)) < 4 * err
    assert err < 0.1 * value


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_dsmc_viscosity_of_the_cooling_state(dim):
    """DSMC, 2000 particles, 2 × 10⁴ collisions each: the elastic gas's N ∫ C is the first
    Sonine 1/ν_η times the known higher-Sonine factor (1.016 spheres, 1.022 disks) within 3σ
    + 1 %, and the cooling gas at ε = 0.8 and 0.6 is η_HCS/η_elastic of Brey, Dufty, Kim &
    Santos (Maxwellian) within 3σ + 2 %. Measured (3D): 1.2687 ± 0.0159 against 1.270;
    1.3670 ± 0.0159 and 1.4923 ± 0.0246 against 1.3661 and 1.5121 (first Sonine).

    The same runs' heat flux: the elastic gas's integral is (d + 2)/(2 ν_κ) times the
    higher-Sonine 1.025 (spheres) or 1.029 (disks) within 3σ + 1.5 %; the cooling spheres'
    is the first-Sonine value with DSMC's a2 (:func:`theory.hcs_thermal_conductivity_ratio`)
    within 3σ + 5 %, the known overestimate of that approximation (6 runs: 5.509 ± 0.141 and
    7.212 ± 0.205 against 5.664 and 7.550 at ε = 0.8 and 0.6). The disks' cooling gas lies
    11 % (ε = 0.8) and 4 % (0.6) below it (4.025 ± 0.074 and 5.794 ± 0.259 against 4.522
    and 6.025), stated, not tested."""
    nu = theory.stress_relaxation_rate_per_collision(1.0, dim)
    elastic = _dsmc_green_kubo(dim, 1.0, 2000, 20000, 1)
    value, err = elastic["viscosity"]
    sonine = {3: 1.016, 2: 1.022}[dim]
    assert abs(value - sonine / nu) < 3 * err + 0.01 * sonine / nu
    value, err = elastic["conductivity"]
    expected = _conductivity_green_kubo(1.0, dim)
    assert abs(value - expected) < 3 * err + 0.015 * expected
    for eps in (0.8, 0.6):
        cooling = _dsmc_green_kubo(dim, eps, 2000, 20000, 1)
        value, err = cooling["viscosity"]
        expected = theory.hcs_viscosity_ratio(eps, dim) / nu
        assert abs(value - expected) < 3 * err + 0.02 * expected
        value, err = cooling["conductivity"]
        print(f"\n{dim}D eps {eps}: conductivity {value:.4f} ± {err:.4f}")
        if dim == 3:
            expected = _conductivity_green_kubo(eps, dim)
            assert abs(value - expected) < 3 * err + 0.05 * expected


def _engine_green_kubo(eps, n=1000, eta=0.01, replicas=4, cpp=2500, step=0.1):
    """N ∫ C of spheres in the engine: ``replicas`` runs of ``cpp`` collisions per particle
    after 10 of warm-up, the stress sampled every ``step``. (The true velocities of a cooling
    run fall as e^(−ζ c/2): 2500 collisions per particle at ε = 0.6 end near T = 10⁻²³¹, above
    the floating-point range's end.)"""
    model = {} if eps == 1.0 else {"restitution": eps, "rescale_every": 20 * n}
    chunk = int(round(step * n / 2))
    series = []
    for seed in range(replicas):
        state = edmd.State.random(n, 3, packing_fraction=eta, seed=seed)
        sim = edmd.Simulation(state, **model)
        sim.run(collisions=10 * n)
        rows = []
        for _ in range(int(cpp / step)):
            sim.run(collisions=chunk)
            rows.append(kinetic_shear_stress(sim.velocities))
        series.append(rows)
    zeta = theory.haff_cooling_rate_per_collision(eps, 3)
    gk = transport.green_kubo(np.array(series), step, max_lag=8.0, decay=zeta / 2)
    return n * gk.integral, n * gk.integral_err


@pytest.mark.slow
def test_engine_viscosity_of_the_cooling_state():
    """Spheres at η = 0.01 (a box of 3 mean free paths, far below the critical length), 1000 of
    them: the elastic gas's N ∫ C within 3σ + 2 % of the dilute 1.016/ν_η (the density
    changes it by about 1 %), and the cooling gas at ε = 0.6 above it by Brey et al.'s
    η_HCS/η_elastic = 1.21 within 3σ + 2 %, and by more than 3σ. Measured: elastic 1.2721 ±
    0.0178 (DSMC 1.2687 ± 0.0159), ε = 0.6 1.5089 ± 0.0515 (first Sonine 1.5121)."""
    nu = theory.stress_relaxation_rate_per_collision(1.0, 3)
    elastic, elastic_err = _engine_green_kubo(1.0)
    assert abs(elastic - 1.016 / nu) < 3 * elastic_err + 0.02 * 1.016 / nu
    cooling, cooling_err = _engine_green_kubo(0.6)
    ratio = cooling / elastic
    ratio_err = ratio * np.hypot(elastic_err / elastic, cooling_err / cooling)
    expected = float(theory.hcs_viscosity_ratio(0.6, 3))
    print(f"\nelastic {elastic:.4f} ± {elastic_err:.4f}; eps 0.6 {cooling:.4f} ± {cooling_err:.4f}")
    assert abs(ratio - expected) < 3 * ratio_err + 0.02 * expected
    assert cooling - elastic > 3 * np.hypot(elastic_err, cooling_err)
