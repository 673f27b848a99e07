"""Closed-form kinetic theory (edmd.analysis.theory) against the literal numbers of VALIDATION.md.

Every expected value below is typed in from docs/VALIDATION.md (or computed by hand
from a formula stated there), never taken from the code's own output.
"""

import math

import numpy as np
import pytest
from scipy import integrate

from edmd.analysis import theory as th

# ----------------------------------------------------------------------------------------------
# VALIDATION.md tables, copied verbatim
# ----------------------------------------------------------------------------------------------

ETA_Z2 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
Z_ACCURATE_2D = [1.236, 1.570, 2.063, 2.829, 4.105, 6.45]
Z_HENDERSON_2D = [1.2361, 1.5703, 2.0638, 2.8333, 4.1250, 6.5312]

ETA_Z3 = [0.1, 0.2, 0.3, 0.4, 0.45]
Z_CS_3D = [1.5213, 2.4062, 3.9738, 6.9259, 9.3847]

ETA_S0 = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5]
S0_2D = [0.8158, 0.6606, 0.4217, 0.2578, 0.1488, 0.0792]
S0_3D = [0.6734, 0.4569, 0.2123, 0.0976, 0.0431, 0.0175]

EPS_A2 = [0.95, 0.9, 0.8, 0.7, 0.6, 0.5]
A2_VNE_2D = [-0.0186, -0.0269, -0.0219, +0.0022, +0.0387, +0.0829]
A2_DSMC_2D = [-0.0206, -0.0309, -0.0295, -0.0087, +0.0241, +0.0626]
A2_VNE_3D = [-0.0097, -0.0146, -0.0126, +0.0013, +0.0239, +0.0525]
A2_DSMC_3D = [-0.0104, -0.0165, -0.0159, -0.0035, +0.0174, +0.0424]

EPS_RATE = [0.95, 0.9, 0.8, 0.7]
RATE_DSMC_2D = [0.04856, 0.09447, 0.17965, 0.2562]
RATE_DSMC_3D = [0.03245, 0.06320, 0.11989, 0.17054]

LC_2D = {
    0.05: [175, 126, 92, 78],
    0.1: [86, 61, 45, 38],
    0.2: [42, 30, 22, 18],
    0.3: [29, 20.5, 14.5, 12],
}

# Haff t0 examples (in σ √(m/T0)): (dim, eta, eps, t0 as quoted)
HAFF_T0 = [
    (2, 0.05, 0.9, 86.5),
    (2, 0.05, 0.8, 45.6),
    (2, 0.1, 0.9, 39.7),
    (2, 0.1, 0.8, 20.9),
    (3, 0.1, 0.9, 17.95),
]


def decimals(x: float) -> int:
    """Number of decimals a table entry is quoted to (17.95 -> 2)."""
    s = repr(float(x))
    return len(s.split(".")[1]) if "." in s else 0


# ----------------------------------------------------------------------------------------------
# Density
# ----------------------------------------------------------------------------------------------


def test_packing_fraction_study_boxes():
    # VALIDATION.md §4: 1500 disks in 50x50 -> eta ≈ 0.47; 64 in 20x20 -> 0.13; 60 -> 0.12.
    assert th.packing_fraction(1500 / 2500, 1.0, 2) == pytest.approx(0.4712, abs=1e-4)
    assert th.packing_fraction(64 / 400, 1.0, 2) == pytest.approx(0.1257, abs=1e-4)
    assert th.packing_fraction(60 / 400, 1.0, 2) == pytest.approx(0.1178, abs=1e-4)
    # 3D: n σ³ = 0.5 -> η = π/12.
    assert th.packing_fraction(0.5, 1.0, 3) == pytest.approx(math.pi / 12, rel=1e-12)
    # diameter enters as σ^d
    assert th.packing_fraction(0.5, 1.2, 3) == pytest.approx(1.728 * math.pi / 12, rel=1e-12)


def test_number_density_inverse_and_vectorised():
    eta = np.array([0.05, 0.1, 0.3])
    for d in (2, 3):
        n = th.number_density(eta, 1.3, d)
        assert isinstance(n, np.ndarray) and n.shape == (3,)
        np.testing.assert_allclose(th.packing_fraction(n, 1.3, d), eta, rtol=1e-12)
    assert th.number_density(math.pi / 4, 1.0, 2) == pytest.approx(1.0)
    assert th.number_density(math.pi / 6, 1.0, 3) == pytest.approx(1.0)


# ----------------------------------------------------------------------------------------------
# Equilibrium EOS
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("eta, z", list(zip(ETA_Z2, Z_HENDERSON_2D)))
def test_henderson_Z_row(eta, z):
    assert round(th.compressibility_factor(eta, 2), 4) == pytest.approx(z, abs=1e-12)


@pytest.mark.parametrize("eta, z", list(zip(ETA_Z3, Z_CS_3D)))
def test_carnahan_starling_Z_row(eta, z):
    assert round(th.compressibility_factor(eta, 3), 4) == pytest.approx(z, abs=1e-12)


def test_contact_values_by_hand():
    # Henderson η = 0.2: (1 - 1.4/16)/0.64 = 0.9125/0.64; CS η = 0.3: 0.85/0.343.
    assert th.contact_value(0.2, 2) == pytest.approx(0.9125 / 0.64, rel=1e-12)
    assert th.contact_value(0.3, 3) == pytest.approx(0.85 / 0.343, rel=1e-12)


@pytest.mark.parametrize("dim, etas, zs", [(2, ETA_Z2, Z_HENDERSON_2D), (3, ETA_Z3, Z_CS_3D)])
def test_virial_route_matches_tabulated_Z(dim, etas, zs):
    # Z = 1 + 2^(d-1) η g(σ) with g(σ) from the same closed form reproduces the EOS row.
    etas = np.array(etas)
    z = th.compressibility_factor_from_contact(etas, th.contact_value(etas, dim), dim)
    np.testing.assert_allclose(z, zs, atol=5e-5)


def test_reference_Z_table():
    for eta, z in zip(ETA_Z2, Z_ACCURATE_2D):
        assert th.reference_Z(eta, 2) == z
    for eta, z in zip(ETA_Z3, Z_CS_3D):
        assert th.reference_Z(eta, 3) == z
    assert th.reference_Z(0.1 + 0.2, 2) == 2.063  # float round-off in the key is tolerated
    with pytest.raises(ValueError, match="not tabulated"):
        th.reference_Z(0.25, 2)
    with pytest.raises(ValueError, match="not tabulated"):
        th.reference_Z(0.5, 3)  # CS table stops at 0.45


def test_henderson_bias_against_accurate_Z():
    # VALIDATION.md: Henderson is ≤ 0.05% off for η ≤ 0.3, +0.5% at 0.5, +1.2% at 0.6.
    for eta in (0.1, 0.2, 0.3):
        assert abs(th.compressibility_factor(eta, 2) / th.reference_Z(eta, 2) - 1) <= 0.0005
    assert th.compressibility_factor(0.5, 2) / th.reference_Z(0.5, 2) - 1 == pytest.approx(
        0.005, abs=0.001
    )
    assert th.compressibility_factor(0.6, 2) / th.reference_Z(0.6, 2) - 1 == pytest.approx(
        0.012, abs=0.001
    )


@pytest.mark.parametrize("dim, row", [(2, S0_2D), (3, S0_3D)])
def test_structure_factor_zero_rows(dim, row):
    got = [round(th.structure_factor_zero(eta, dim), 4) for eta in ETA_S0]
    np.testing.assert_allclose(got, row, atol=1e-12)


def test_structure_factor_is_inverse_compressibility():
    # S(0) = 1/(∂(nZ)/∂η) (n ∝ η): a numerical derivative of the EOS, independent of the S(0) form.
    h = 1e-6
    for dim in (2, 3):
        for eta in (0.1, 0.3):
            dnz = (
                (eta + h) * th.compressibility_factor(eta + h, dim)
                - (eta - h) * th.compressibility_factor(eta - h, dim)
            ) / (2 * h)
            assert th.structure_factor_zero(eta, dim) == pytest.approx(1 / dnz, rel=1e-7)


# ----------------------------------------------------------------------------------------------
# Collision frequency
# ----------------------------------------------------------------------------------------------


def test_lue_2005_mean_free_time():
    # DynamO regression (Lue 2005): 3D, nσ³ = 0.5, T = 1: 1/ω = 0.13031 (1%).
    eta = math.pi * 0.5 / 6
    assert th.mean_free_time(eta, 1.0, dim=3) == pytest.approx(0.13031, rel=0.01)


def test_enskog_frequency_by_hand_and_scaling():
    # 2D η = π/4 · 0.1 (n = 0.1): ω = 2 · 0.1 · g · √π.
    eta = math.pi / 40
    g = (1 - 7 * eta / 16) / (1 - eta) ** 2
    assert th.enskog_collision_frequency(eta, 1.0, dim=2) == pytest.approx(
        0.2 * g * math.sqrt(math.pi), rel=1e-12
    )
    # ω ∝ √(T/m); at fixed η, ω ∝ 1/σ.
    w = th.enskog_collision_frequency(0.2, 1.0, dim=3)
    assert th.enskog_collision_frequency(0.2, 4.0, 1.0, dim=3) == pytest.approx(2 * w)
    assert th.enskog_collision_frequency(0.2, 1.0, 4.0, dim=3) == pytest.approx(w / 2)
    assert th.enskog_collision_frequency(0.2, 1.0, 1.0, 2.0, dim=3) == pytest.approx(w / 2)


def test_mean_free_path_by_hand():
    # 2D n = 0.1 (η = π/40): λ = 1/(2√2 · 0.1 · g); 3D n = 0.5: λ = 1/(√2 π · 0.5 · g).
    eta2 = math.pi / 40
    g2 = (1 - 7 * eta2 / 16) / (1 - eta2) ** 2
    assert th.mean_free_path(eta2, 1.0, 2) == pytest.approx(1 / (2 * math.sqrt(2) * 0.1 * g2))
    eta3 = math.pi / 12
    g3 = (1 - eta3 / 2) / (1 - eta3) ** 3
    assert th.mean_free_path(eta3, 1.0, 3) == pytest.approx(1 / (math.sqrt(2) * math.pi * 0.5 * g3))
    # λ = mean thermal speed × mean free time (v̄ = √(πT/2m) in 2D, √(8T/πm) in 3D).
    assert th.mean_free_path(eta2, 1.0, 2) == pytest.approx(
        math.sqrt(math.pi / 2) * th.mean_free_time(eta2, 1.0, dim=2), rel=1e-12
    )
    assert th.mean_free_path(eta3, 1.0, 3) == pytest.approx(
        math.sqrt(8 / math.pi) * th.mean_free_time(eta3, 1.0, dim=3), rel=1e-12
    )


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eta", [0.05, 0.2, 0.4])
def test_z_from_collision_rate_equals_z_from_contact(dim, eta):
    # Exact identity: Z − 1 = (√π σ/(2d)) √(m/T) ω_E equals 2^(d−1) η g(σ), for any T, m, σ.
    for T, m, sigma in [(1.0, 1.0, 1.0), (2.5, 0.7, 1.9)]:
        w = th.enskog_collision_frequency(eta, T, m, sigma, dim=dim)
        z_rate = th.z_from_collision_rate(w, T, m, sigma, dim)
        z_contact = 1 + 2 ** (dim - 1) * eta * th.contact_value(eta, dim)
        assert z_rate == pytest.approx(z_contact, rel=1e-12)
    # ... and hence the tabulated Henderson / CS values.
    if dim == 3 and eta == 0.4:
        w = th.enskog_collision_frequency(0.4, 1.0, dim=3)
        assert th.z_from_collision_rate(w, 1.0, 1.0, 1.0, 3) == pytest.approx(6.9259, abs=1e-4)
    if dim == 2 and eta == 0.4:
        w = th.enskog_collision_frequency(0.4, 1.0, dim=2)
        assert th.z_from_collision_rate(w, 1.0, 1.0, 1.0, 2) == pytest.approx(2.8333, abs=1e-4)


# ----------------------------------------------------------------------------------------------
# Cooling
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dim, row", [(2, A2_VNE_2D), (3, A2_VNE_3D)])
def test_van_noije_ernst_a2_rows(dim, row):
    got = [round(th.sonine_a2_van_noije_ernst(e, dim), 4) for e in EPS_A2]
    np.testing.assert_allclose(got, row, atol=1e-12)
    assert th.sonine_a2_van_noije_ernst(1.0, dim) == 0.0
    assert th.sonine_a2_van_noije_ernst(1 / math.sqrt(2), dim) == pytest.approx(0.0, abs=1e-15)


def test_dsmc_tables():
    for e, a in zip(EPS_A2, A2_DSMC_2D):
        assert th.sonine_a2_dsmc(e, 2) == a
    for e, a in zip(EPS_A2, A2_DSMC_3D):
        assert th.sonine_a2_dsmc(e, 3) == a
    for e, r in zip(EPS_RATE, RATE_DSMC_2D):
        assert th.cooling_rate_dsmc(e, 2) == r
    for e, r in zip(EPS_RATE, RATE_DSMC_3D):
        assert th.cooling_rate_dsmc(e, 3) == r
    np.testing.assert_array_equal(th.sonine_a2_dsmc(np.array([0.9, 0.5]), 2), [-0.0309, 0.0626])
    with pytest.raises(ValueError, match="not tabulated"):
        th.sonine_a2_dsmc(0.85, 2)
    with pytest.raises(ValueError, match="not tabulated"):
        th.cooling_rate_dsmc(0.6, 3)  # rate table stops at 0.7


@pytest.mark.parametrize("dim, row", [(2, RATE_DSMC_2D), (3, RATE_DSMC_3D)])
def test_maxwellian_cooling_rate_within_0p6_percent_of_dsmc(dim, row):
    # VALIDATION.md §3: DSMC −d ln T/dc is within 0.6% of (1 − ε²)/d.
    got = th.haff_cooling_rate_per_collision(np.array(EPS_RATE), dim)
    np.testing.assert_allclose(got, (1 - np.array(EPS_RATE) ** 2) / dim, rtol=1e-14)
    np.testing.assert_allclose(got, row, rtol=0.006)


def test_sonine_corrected_cooling_rate_by_hand():
    # ε = 0.8, d = 2, a2 = -0.0295, a3 = 0.01: 0.09 (1 + 3a2/16 + a3/64)/(1 − a2/16 − a3/64).
    a2, a3 = -0.0295, 0.01
    expected = 0.18 * (1 + 3 * a2 / 16 + a3 / 64) / (1 - a2 / 16 - a3 / 64)
    assert th.haff_cooling_rate_per_collision(0.8, 2, a2, a3) == pytest.approx(expected)
    assert th.haff_cooling_rate_per_collision(0.8, 2, a2, a3) == pytest.approx(0.17873, abs=5e-5)


def test_haff_temperature_collisions():
    # T(c) = T0 exp(−(1 − ε²) c/d): ε = 0.9, d = 2, c = 10 -> exp(−0.95); density independent.
    assert th.haff_temperature_collisions(10, 0.9, 2) == pytest.approx(math.exp(-0.95))
    assert th.haff_temperature_collisions(10, 0.9, 3, T0=2.0) == pytest.approx(
        2 * math.exp(-0.19 * 10 / 3)
    )
    assert th.haff_temperature_collisions(7.0, 1.0, 2) == 1.0


@pytest.mark.parametrize("dim, eta, eps, t0", HAFF_T0)
def test_haff_t0_examples_use_van_noije_ernst_a2(dim, eta, eps, t0):
    # The quoted t0 values of VALIDATION.md §3 are reproduced, to the digits quoted, with the
    # first-Sonine (van Noije–Ernst) a2. Neither a2 = 0 nor the DSMC a2 reproduces all five:
    # a2 = 0 gives 86.07, 45.43, 39.51, 20.85, 17.90; DSMC a2 gives 86.58, 45.68, 39.74, 20.97,
    # 17.95 (86.6, 45.7, 21.0 after rounding).
    nd = decimals(t0)
    a2 = th.sonine_a2_van_noije_ernst(eps, dim)
    assert round(th.haff_t0(eps, eta, dim=dim, a2=a2), nd) == pytest.approx(t0, abs=1e-9)


def test_haff_t0_examples_not_from_zero_or_dsmc_a2():
    quoted = [t0 for *_, t0 in HAFF_T0]
    for a2_of in (lambda eps, dim: 0.0, th.sonine_a2_dsmc):
        rounded = [
            round(th.haff_t0(eps, eta, dim=dim, a2=a2_of(eps, dim)), decimals(t0))
            for dim, eta, eps, t0 in HAFF_T0
        ]
        assert rounded != quoted


def test_haff_t0_scaling_and_law():
    # t0 ∝ 1/√T0 and ∝ σ at fixed η; infinite when elastic.
    base = th.haff_t0(0.9, 0.1, dim=2)
    assert th.haff_t0(0.9, 0.1, T0=4.0, dim=2) == pytest.approx(base / 2)
    assert th.haff_t0(0.9, 0.1, 1.0, 1.0, 3.0, dim=2) == pytest.approx(3 * base)
    assert th.haff_t0(1.0, 0.1, dim=2) == math.inf
    # T(t) = T0 / (1 + t/t0)²
    assert th.haff_temperature(0.0, 2.0, 10.0) == 2.0
    assert th.haff_temperature(10.0, 2.0, 10.0) == pytest.approx(0.5)
    np.testing.assert_allclose(
        th.haff_temperature(np.array([0, 10, 30]), 1.0, 10.0), [1, 0.25, 1 / 16]
    )


def test_haff_time_and_collision_laws_agree():
    # dc/dt = ω_E(T) ∝ √T with Maxwellian a2 = 0: T(t) from Haff, integrate c(t) = ∫ ω_E dt, and
    # check T(c) = exp(−(1 − ε²) c/d).
    eps, eta, dim = 0.8, 0.1, 2
    t0 = th.haff_t0(eps, eta, dim=dim)
    t = 3 * t0
    w0 = th.enskog_collision_frequency(eta, 1.0, dim=dim)
    c = w0 * t0 * math.log(1 + t / t0)  # ∫ w0 / (1 + s/t0) ds
    assert th.haff_temperature(t, 1.0, t0) == pytest.approx(
        th.haff_temperature_collisions(c, eps, dim), rel=1e-12
    )


def test_finite_n_a2_bias_values():
    # VALIDATION.md §2: −1.0e-3 for 1000 disks, −0.017 for 60.
    assert th.sonine_a2_finite_n(1000, 2) == pytest.approx(-1.0e-3, rel=1e-12)
    assert round(th.sonine_a2_finite_n(60, 2), 3) == -0.017
    # N = 2 with zero momentum: both speeds are equal, so a2 = −2/(d+2) exactly
    assert th.sonine_a2_finite_n(2, 2) == pytest.approx(-2 / 4)
    assert th.sonine_a2_finite_n(2, 3) == pytest.approx(-2 / 5)


@pytest.mark.parametrize("dim, n", [(2, 60), (3, 60), (2, 20)])
def test_finite_n_a2_bias_monte_carlo(dim, n):
    # Independent check: Gaussian velocities, total momentum removed, fixed energy (a2 is scale
    # free), estimator a2 = d/(d+2) ⟨v⁴⟩/⟨v²⟩² − 1 averaged over many snapshots.
    rng = np.random.default_rng(12345 + 7 * dim + n)
    m = 20000
    v = rng.standard_normal((m, n, dim))
    v -= v.mean(axis=1, keepdims=True)
    s = (v**2).sum(-1)
    a2 = dim / (dim + 2) * (s**2).mean(1) / s.mean(1) ** 2 - 1
    err = a2.std() / math.sqrt(m)
    assert abs(a2.mean() - th.sonine_a2_finite_n(n, dim)) < 4 * err


def test_a2_relaxation_rate():
    # e-folding 2 collisions per particle in 2D, 1.9 in 3D.
    assert th.a2_relaxation_rate(2) == 0.5
    assert round(1 / th.a2_relaxation_rate(3), 1) == 1.9


def test_critical_length_table_and_dilute_guide():
    for eta, row in LC_2D.items():
        for eps, lc in zip(EPS_RATE, row):
            assert th.critical_length_2d(eta, eps) == lc
    with pytest.raises(ValueError, match="tabulated"):
        th.critical_length_2d(0.15, 0.9)
    with pytest.raises(ValueError, match="tabulated"):
        th.critical_length_2d(0.1, 0.6)
    # dilute guide 10 λ/√(1 − ε²): by hand at η = 0.05, ε = 0.8 (n = 0.2/π)
    g = (1 - 7 * 0.05 / 16) / 0.95**2
    lam = 1 / (2 * math.sqrt(2) * (0.2 / math.pi) * g)
    assert th.critical_length_dilute(0.05, 0.8, 2) == pytest.approx(10 * lam / 0.6)
    # a rough guide: within 15% of the 2D table at η = 0.05 (it runs ≈ 7% low)
    for eps, lc in zip(EPS_RATE, LC_2D[0.05]):
        assert th.critical_length_dilute(0.05, eps, 2) == pytest.approx(lc, rel=0.15)
    assert th.critical_length_dilute(0.05, 1.0, 2) == math.inf


# ----------------------------------------------------------------------------------------------
# Maxwell–Boltzmann
# ----------------------------------------------------------------------------------------------


def test_speed_pdf_values_by_hand():
    # 2D at v = 1, T = m = 1: e^{−1/2}; 3D: 4π (1/2π)^{3/2} e^{−1/2} = √(2/π) e^{−1/2}.
    assert th.maxwell_boltzmann_speed_pdf(1.0, 1.0, 1.0, 2) == pytest.approx(0.6065307, rel=1e-6)
    assert th.maxwell_boltzmann_speed_pdf(1.0, 1.0, 1.0, 3) == pytest.approx(0.4839414, rel=1e-6)
    # 2D, T = 0.25, m = 2, v = 0.5: (m v/T) exp(−m v²/2T) = 4 e^{−1}
    assert th.maxwell_boltzmann_speed_pdf(0.5, 0.25, 2.0, 2) == pytest.approx(4 / math.e)
    np.testing.assert_array_equal(
        th.maxwell_boltzmann_speed_pdf(np.array([-1.0, 0.0]), 1, 1, 3), [0.0, 0.0]
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_speed_pdf_normalised_with_right_mean_square(dim):
    T, m = 0.7, 1.3
    norm = integrate.quad(lambda v: th.maxwell_boltzmann_speed_pdf(v, T, m, dim), 0, np.inf)[0]
    msq = integrate.quad(lambda v: v * v * th.maxwell_boltzmann_speed_pdf(v, T, m, dim), 0, np.inf)[
        0
    ]
    assert norm == pytest.approx(1.0, rel=1e-8)
    assert m * msq / dim == pytest.approx(T, rel=1e-8)  # T = m⟨v²⟩/d


def test_v2_pdf():
    # 2D: exponential with mean 2T/m: f(s) = (m/2T) exp(−m s/2T); T = 0.5, m = 1, s = 1: e^{−1}.
    assert th.maxwell_boltzmann_v2_pdf(1.0, 0.5, 1.0, 2) == pytest.approx(1 / math.e)
    assert th.maxwell_boltzmann_v2_pdf(0.0, 0.5, 1.0, 2) == pytest.approx(1.0)
    for dim in (2, 3):
        T, m = 0.246, 1.0

        def pdf(s, T=T, m=m, dim=dim):
            return th.maxwell_boltzmann_v2_pdf(s, T, m, dim)

        norm = integrate.quad(pdf, 0, np.inf)[0]
        mean = integrate.quad(lambda s, pdf=pdf: s * pdf(s), 0, np.inf)[0]
        assert norm == pytest.approx(1.0, rel=1e-7)
        assert mean == pytest.approx(dim * T / m, rel=1e-7)
    # change of variables s = v²: f_s(s) = f_v(√s)/(2√s)
    s = np.array([0.1, 0.5, 2.0])
    for dim in (2, 3):
        np.testing.assert_allclose(
            th.maxwell_boltzmann_v2_pdf(s, 0.8, 1.1, dim),
            th.maxwell_boltzmann_speed_pdf(np.sqrt(s), 0.8, 1.1, dim) / (2 * np.sqrt(s)),
            rtol=1e-12,
        )


def test_temperature_standard_error_study_figure_1():
    # 1500 disks, T = 0.246: 0.246 √(2/3000) = 0.00635; the study quotes ± 0.007.
    se = th.temperature_standard_error(0.246, 1500, 2)
    assert se == pytest.approx(0.00635, abs=1e-5)
    assert abs(se - 0.007) < 0.001
    assert th.temperature_standard_error(1.0, 1000, 3) == pytest.approx(math.sqrt(2 / 3000))


def test_temperature_standard_error_monte_carlo():
    rng = np.random.default_rng(7)
    T, n, d, m = 0.246, 1500, 2, 4000
    v = rng.normal(scale=math.sqrt(T), size=(m, n, d))
    that = (v**2).sum(axis=(1, 2)) / (d * n)
    # std of the sample std over m = 4000 snapshots is ≈ 1.1%; allow 5%
    assert that.std() == pytest.approx(th.temperature_standard_error(T, n, d), rel=0.05)


# ----------------------------------------------------------------------------------------------
# Enskog transport coefficients
# ----------------------------------------------------------------------------------------------


def _mansour_disks(eta, T):
    """Malek Mansour, Garcia & Baras, Phys. Rev. E 73, 016121 (2006), Eqs. 8, 10 and 11 as
    printed (Gass's hard-disk Enskog theory; σ = m = k_B = 1, n the number density)."""
    n = 4 * eta / math.pi
    g2 = (1 - 7 * n * math.pi / 64) / (1 - n * math.pi / 4) ** 2
    png = math.pi * n * g2
    viscosity = 0.2555 * n * math.sqrt(math.pi) * (1 + 2 / png + 0.4365 * png) * math.sqrt(T)
    conductivity = 1.029 * n * math.sqrt(math.pi) * (1.5 + 2 / png + 0.4359 * png) * math.sqrt(T)
    return viscosity, conductivity


@pytest.mark.parametrize("eta", [0.01, 0.1, 0.2, 0.3, 0.5])
@pytest.mark.parametrize("T", [1.0, 2.5])
def test_enskog_disks_are_mansour_garcia_baras_eqs_8_and_10(eta, T):
    visc, cond = _mansour_disks(eta, T)
    assert th.enskog_shear_viscosity(eta, T, dim=2) == pytest.approx(visc, rel=1e-12)
    assert th.enskog_thermal_conductivity(eta, T, dim=2) == pytest.approx(cond, rel=1e-12)


def test_enskog_disks_by_hand():
    # dilute limit: Gass's Sonine-corrected Boltzmann values 1.022 (1/2) √(m T/π)/σ and
    # 1.029 · 2 √(T/(π m))/σ
    assert th.enskog_shear_viscosity(1e-9, dim=2) == pytest.approx(1.022 / (2 * math.sqrt(math.pi)))
    assert th.enskog_thermal_conductivity(1e-9, dim=2) == pytest.approx(2.058 / math.sqrt(math.pi))
    # η = 0.1: 0.314, the value Mansour et al.'s Eq. 8 gives there (χ = 0.95625/0.81, y = 0.2)
    chi = (1 - 0.7 / 16) / 0.81
    visc = 1.022 / (2 * math.sqrt(math.pi)) * (1 / chi + 0.2 + 0.8730 * 0.04 * chi)
    assert th.enskog_shear_viscosity(0.1, dim=2) == pytest.approx(visc, rel=1e-12)
    assert round(visc, 3) == 0.314
    # units: η ∝ √(m T)/σ, λ ∝ √(T/m)/σ in 2D
    v, c = th.enskog_shear_viscosity(0.2, dim=2), th.enskog_thermal_conductivity(0.2, dim=2)
    assert th.enskog_shear_viscosity(0.2, 4.0, 9.0, 2.0, dim=2) == pytest.approx(v * 6 / 2)
    assert th.enskog_thermal_conductivity(0.2, 4.0, 9.0, 2.0, dim=2) == pytest.approx(
        c * (2 / 3) / 2
    )


def test_enskog_spheres_unchanged():
    # Chapman & Cowling §16.5 at η = 0.1 (the README's 0.2232 and 0.9524), and the σ² units
    assert round(th.enskog_shear_viscosity(0.1), 4) == 0.2232
    assert round(th.enskog_thermal_conductivity(0.1), 4) == 0.9524
    assert th.enskog_shear_viscosity(0.1, dim=3) == th.enskog_shear_viscosity(0.1)
    assert th.enskog_shear_viscosity(0.1, 1.0, 1.0, 2.0) == pytest.approx(
        th.enskog_shear_viscosity(0.1) / 4
    )


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eta", [0.05, 0.2, 0.4])
def test_enskog_is_the_d_dimensional_first_sonine_form(dim, eta):
    """Both dimensions are one formula in y = 2^(d−1) η: sonine · dilute ·
    [(1/χ)(1 + a y χ)² + c y² χ/sonine] with a = 2/(d+2), c = 16d/(π(d+2)²) (viscosity) and
    a = 3/(d+2), c = 16(d−1)/(π(d+2)²) (conductivity). The coefficients are printed to four
    digits (0.7614 for 0.76153), which at η = 0.4 in 3D is 1.4e-4 of the value."""
    d = dim
    chi = th.contact_value(eta, d)
    y = 2 ** (d - 1) * eta
    eta0 = (d + 2) * math.gamma(d / 2) / (8 * math.pi ** ((d - 1) / 2))
    lam0 = d * (d + 2) / (2 * (d - 1)) * eta0
    sonine_v, sonine_c = (1.022, 1.029) if d == 2 else (1.016, 1.025)
    for value, dilute, sonine, a, c in (
        (th.enskog_shear_viscosity(eta, dim=d), eta0, sonine_v, 2 / (d + 2), 16 * d),
        (th.enskog_thermal_conductivity(eta, dim=d), lam0, sonine_c, 3 / (d + 2), 16 * (d - 1)),
    ):
        c = c / (math.pi * (d + 2) ** 2)
        form = sonine * dilute * ((1 + a * y * chi) ** 2 / chi + c * y * y * chi / sonine)
        assert value == pytest.approx(form, rel=2e-4)


def test_self_diffusion_by_hand():
    # spheres: D_E = (3/(8 n σ² χ)) √(T/(π m)) (Speedy's D₀ over χ); at n σ³ = 0.5 that is 0.1959,
    # 21 % below Lue's simulated 0.247 (the correlated-collision enhancement)
    eta = math.pi / 12
    chi = (1 - eta / 2) / (1 - eta) ** 3
    d_e = 3 / (8 * 0.5 * chi) / math.sqrt(math.pi)
    assert th.enskog_self_diffusion(eta) == pytest.approx(d_e, rel=1e-12)
    assert round(d_e, 4) == 0.1959
    # disks: (1/(2 n σ χ)) √(T/(π m)), Henderson's χ
    n = 4 * 0.1 / math.pi
    chi = (1 - 0.7 / 16) / 0.81
    assert th.enskog_self_diffusion(0.1, dim=2) == pytest.approx(
        1 / (2 * n * chi * math.sqrt(math.pi)), rel=1e-12
    )
    # units √(T/m) σ
    assert th.enskog_self_diffusion(0.2, 4.0, 9.0, 2.0, dim=3) == pytest.approx(
        th.enskog_self_diffusion(0.2, dim=3) * (2 / 3) * 2
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_hcs_self_diffusion_is_the_current_balance(dim):
    """D = (T/m)/(ν_D − ζ/2) with ν_D = ((1 + ε)/2) 2ω/d and ζ = ω · (cooling per collision),
    assembled from the module's own collision frequency and Haff rate; elastic at ε = 1."""
    eta, T = 0.2, 1.7
    w = th.enskog_collision_frequency(eta, T, dim=dim)
    for eps in (1.0, 0.9, 0.5):
        nu = (1 + eps) / 2 * 2 * w / dim
        zeta = w * th.haff_cooling_rate_per_collision(eps, dim)
        expected = T / (nu - zeta / 2)
        assert th.hcs_self_diffusion(eps, eta, T, dim=dim) == pytest.approx(expected, rel=1e-12)
    assert th.hcs_self_diffusion(1.0, eta, T, dim=dim) == pytest.approx(
        th.enskog_self_diffusion(eta, T, dim=dim), rel=1e-12
    )
    # the mean-squared displacement per collision per particle, 2 d D/ω, is T-free
    for T2 in (0.01, 1.0, 30.0):
        per = 2 * dim * th.hcs_self_diffusion(0.8, eta, T2, dim=dim)
        per /= th.enskog_collision_frequency(eta, T2, dim=dim)
        assert th.msd_per_collision(0.8, eta, dim=dim) == pytest.approx(per, rel=1e-12)
    with pytest.raises(ValueError, match="restitution"):
        th.hcs_self_diffusion(1.2, eta, dim=dim)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [0.95, 0.8, 0.6])
def test_white_noise_a2_shares_the_cooling_states_collision_moments(dim, eps):
    """Linearised in a2, the steady ⟨v⁴⟩ balance reads R4 = 2(d+2)(1 + a2) R2 in the cooling
    state and R4 = 2(d+2)(1 + δ) R2 under white noise (R2, R4 the collision moments), so with
    R2 = (1 − ε²)(1 + 3a2/16) both formulas are N/D_cooling and N/D_heated with the same
    numerator N, and D_heated − D_cooling = 2(d+2) R2 (16/(1 + ε)) = 32(d+2)(1 − ε) at δ = 0."""
    n = 16 * (1 - eps) * (1 - 2 * eps**2)
    d_cooling = n / th.sonine_a2_van_noije_ernst(eps, dim)
    d_heated = n / th.white_noise_a2(eps, dim)
    assert d_cooling - d_heated == pytest.approx(-32 * (dim + 2) * (1 - eps), rel=1e-12)
    # finite kicks: K → ∞ is the limit; fewer kicks make a2 less negative (ε > 1/√2)
    assert th.white_noise_a2(eps, dim, 1e12) == pytest.approx(th.white_noise_a2(eps, dim))
    if eps > 0.75:
        assert th.white_noise_a2(eps, dim, 10.0) > th.white_noise_a2(eps, dim, 100.0)
        assert th.white_noise_a2(eps, dim, 100.0) > th.white_noise_a2(eps, dim)


def test_white_noise_a2_values():
    # ε = 0.8: −0.0135 (2D), −0.0087 (3D); with 15 kicks per collision in 3D, δ = 0.004
    assert round(th.white_noise_a2(0.8, 2), 4) == -0.0135
    assert round(th.white_noise_a2(0.8, 3), 4) == -0.0087
    assert round(th.white_noise_a2(0.8, 3, 14.8), 4) == -0.0074
    assert th.white_noise_a2(1.0, 3) == 0.0
    with pytest.raises(ValueError, match="kicks per collision"):
        th.white_noise_a2(0.8, 3, 0.0)


def test_enskog_refuses_other_dimensions():
    for f in (th.enskog_shear_viscosity, th.enskog_thermal_conductivity):
        with pytest.raises(ValueError, match="dimension must be 2"):
            f(0.1, dim=4)
        with pytest.raises(ValueError, match="packing fraction"):
            f(1.2, dim=2)


# ----------------------------------------------------------------------------------------------
# Input checking
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad_dim", [1, 4, 0, "2", True])
def test_bad_dimension_rejected(bad_dim):
    with pytest.raises(ValueError, match="dimension must be 2"):
        th.contact_value(0.1, bad_dim)
    with pytest.raises(ValueError, match="dimension must be 2"):
        th.enskog_collision_frequency(0.1, 1.0, dim=bad_dim)
    with pytest.raises(ValueError, match="dimension must be 2"):
        th.a2_relaxation_rate(bad_dim)


@pytest.mark.parametrize("bad_eta", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_bad_packing_fraction_rejected(bad_eta):
    for f in (th.contact_value, th.compressibility_factor, th.structure_factor_zero):
        with pytest.raises(ValueError):
            f(bad_eta, 2)
    with pytest.raises(ValueError, match="packing fraction|NaN"):
        th.number_density(bad_eta, 1.0, 3)
    with pytest.raises(ValueError):
        th.contact_value(np.array([0.1, bad_eta]), 3)


def test_other_bad_inputs_rejected():
    with pytest.raises(ValueError, match="packing fraction"):
        th.packing_fraction(2.0, 1.0, 2)  # η = π/2
    with pytest.raises(ValueError, match="restitution"):
        th.sonine_a2_van_noije_ernst(1.1, 2)
    with pytest.raises(ValueError, match="temperature"):
        th.enskog_collision_frequency(0.1, -1.0, dim=2)
    with pytest.raises(ValueError, match="mass"):
        th.maxwell_boltzmann_speed_pdf(1.0, 1.0, 0.0, 2)


def test_scalar_in_float_out_array_in_array_out():
    assert type(th.contact_value(0.1, 2)) is float
    out = th.compressibility_factor(np.array([[0.1, 0.2], [0.3, 0.4]]), 2)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(np.round(out, 4), [[1.2361, 1.5703], [2.0638, 2.8333]])


def test_critical_length_3d_table():
    # VALIDATION.md §3, 3D: η = 0.05 → 80, 57, 42, 36; η = 0.1 → 40, 28.5, 21, 17
    for eta, row in {0.05: (80, 57, 42, 36), 0.1: (40, 28.5, 21, 17)}.items():
        for eps, lc in zip((0.95, 0.9, 0.8, 0.7), row):
            assert th.critical_length(eta, eps, 3) == lc
    assert th.critical_length(0.1, 0.9, 2) == th.critical_length_2d(0.1, 0.9) == 61
    with pytest.raises(ValueError):
        th.critical_length(0.2, 0.9, 3)
