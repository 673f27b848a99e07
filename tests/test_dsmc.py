"""Homogeneous DSMC (edmd.dsmc): its exact laws (energy and momentum of elastic collisions),
its clock against the dilute Enskog collision frequency, the cooling rate against the energy
books, the heated steady temperature against kinetic theory, its cooling-state a2 against the
project's DSMC table, and the engine's white-noise steady state against it."""

import math

import numpy as np
import pytest

import edmd
from edmd import dsmc
from edmd.analysis import theory
from edmd.analysis.eos import block_average
from edmd.errors import InvalidParameterError


def _omega(T, dim):
    """The dilute collision frequency per particle in DSMC units (n σ^(d−1) = m = 1), written
    out here rather than taken from dsmc.collision_frequency."""
    return (2.0 if dim == 2 else 4.0) * math.sqrt(math.pi * T)


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_collisions_keep_energy_and_the_clock_runs_at_enskogs_rate(dim):
    run = dsmc.homogeneous(2000, dim, 1.0, collisions_per_particle=40, seed=1)
    assert np.allclose(run.temperature, run.temperature[0], rtol=1e-12, atol=0)
    # c = ω t: 40 collisions per particle of 2000 particles, ω within 1.5 % (shot noise 0.2 %
    # from 4 × 10⁴ collisions, plus the slowly drifting majorant's draws)
    rate = run.c[-1] / run.time[-1]
    assert rate == pytest.approx(_omega(run.temperature[0], dim), rel=0.015)
    # an equilibrium gas stays Maxwellian: a2 at the finite-N offset within its noise
    a2, err = block_average(run.after(5.0), 5)
    assert abs(a2 - theory.sonine_a2_finite_n(2000, dim)) < 4 * err + 0.003


@pytest.mark.parametrize("dim", [2, 3])
def test_cooling_follows_the_energy_books(dim):
    """−d ln T/dc = ((1 − ε²)/d)(1 + 3a2/16)/(1 − a2/16) with the run's own a2 (a3 left out,
    a 10⁻⁴ term here), and the momentum stays zero."""
    eps = 0.8
    run = dsmc.homogeneous(5000, dim, eps, collisions_per_particle=60, seed=2)
    keep = run.c >= 10
    slope = -np.polyfit(run.c[keep], np.log(run.temperature[keep]), 1)[0]
    a2 = run.a2[keep].mean()
    expected = theory.haff_cooling_rate_per_collision(eps, dim, a2=a2)
    assert slope == pytest.approx(expected, rel=0.01)
    assert slope != pytest.approx((1 - eps**2) / dim * 0.9, rel=0.01)
    # the cooling state has the cooling state's shape (table ± 0.003, plus noise)
    assert abs(a2 - theory.sonine_a2_dsmc(eps, dim)) < 0.01


@pytest.mark.parametrize("dim", [2, 3])
def test_heated_gas_settles_at_the_balance_of_noise_and_cooling(dim):
    """m ξ0² = ζ T, ζ = ((1 − ε²)/d) ω(T) (1 + 3a2/16): T = (d ξ0²/(c_d (1 − ε²) √π (1 +
    3a2/16)))^(2/3), c_d √(π T) = ω."""
    eps, xi = 0.8, 1.0
    run = dsmc.homogeneous(
        4000, dim, eps, collisions_per_particle=120, driving=edmd.WhiteNoise(xi, 1.0), seed=3
    )
    keep = run.c >= 30
    T, T_err = block_average(run.temperature[keep], 10)
    a2 = run.a2[keep].mean()
    expected = (dim * xi / (_omega(1.0, dim) * (1 - eps**2) * (1 + 3 * a2 / 16))) ** (2 / 3)
    assert T == pytest.approx(expected, rel=0.01)
    assert dsmc.white_noise_temperature(xi, eps, dim) == pytest.approx(
        expected * (1 + 3 * a2 / 16) ** (2 / 3), rel=1e-12
    )
    assert dsmc.collision_frequency(T, dim) == pytest.approx(_omega(T, dim), rel=1e-12)
    assert dsmc.kick_rate(7.0, xi, eps, dim) == pytest.approx(
        7.0 * _omega(dsmc.white_noise_temperature(xi, eps, dim), dim), rel=1e-12
    )
    assert abs(T - expected) < 4 * T_err + 0.002 * expected


def test_a_long_cooling_run_keeps_its_shape():
    """Thousands of collisions per particle, a dozen rescalings: the centre of mass is removed
    at each, so the round-off momentum (which does not cool) never swamps the thermal speeds
    (without it, spheres at ε = 0.8 froze into a2 = −0.4 after c ≈ 1100)."""
    run = dsmc.homogeneous(300, 3, 0.8, collisions_per_particle=2000, sample_every=10, seed=3)
    late = run.c >= 1000
    # (300 particles: a single sample's a2 scatters by ±0.07)
    assert np.all(np.abs(run.a2[late]) < 0.25)
    assert abs(run.a2[late].mean() - theory.sonine_a2_dsmc(0.8, 3)) < 0.02
    # and it still cools at the cooling state's rate: the median step of ln T over 10
    # collisions per particle (the rescalings' jumps are a tenth of the steps)
    step = np.median(np.diff(np.log(run.temperature[late])))
    assert step == pytest.approx(-10 * theory.haff_cooling_rate_per_collision(0.8, 3), rel=0.1)


def test_runs_repeat_and_refuse_bad_input():
    a = dsmc.homogeneous(500, 2, 0.9, collisions_per_particle=5, seed=7)
    b = dsmc.homogeneous(500, 2, 0.9, collisions_per_particle=5, seed=7)
    assert np.array_equal(a.a2, b.a2) and np.array_equal(a.temperature, b.temperature)
    with pytest.raises(InvalidParameterError, match="dim must be 2 or 3"):
        dsmc.homogeneous(100, 4, 0.9, collisions_per_particle=1)
    with pytest.raises(InvalidParameterError, match="restitution must be in"):
        dsmc.homogeneous(100, 2, 1.5, collisions_per_particle=1)
    with pytest.raises(InvalidParameterError, match="n >= 2"):
        dsmc.homogeneous(1, 2, 0.9, collisions_per_particle=1)
    with pytest.raises(InvalidParameterError, match="kick_rate needs driving"):
        dsmc.homogeneous(100, 2, 0.9, collisions_per_particle=1, kick_rate=5.0)
    with pytest.raises(InvalidParameterError, match="only with edmd.WhiteNoise"):
        dsmc.homogeneous(100, 2, 0.9, collisions_per_particle=1, driving=edmd.Andersen(1.0, 1.0))
    with pytest.raises(InvalidParameterError, match="spin_temperature must be positive"):
        dsmc.homogeneous(100, 2, 0.9, collisions_per_particle=1, roughness=0.5, spin_temperature=0)
    with pytest.raises(InvalidParameterError, match="tangential restitution beta"):
        dsmc.homogeneous(100, 2, 0.9, collisions_per_particle=1, roughness=1.5)


def _self_diffusion_over_first_sonine(dim, n, cpp, seed):
    """D from DSMC's free flights (the MSD's slope in time over c ≥ 10) over Enskog's first
    approximation at the same density and the run's T, d T/(2 m ω) (DSMC units:
    n σ^(d−1) = m = 1)."""
    run = dsmc.homogeneous(
        n, dim, 1.0, collisions_per_particle=cpp, track_displacements=True, seed=seed
    )
    keep = run.c >= 10
    slope = np.polyfit(run.time[keep], run.msd[keep], 1)[0]
    temperature = run.temperature[0]
    return slope / (2 * dim) / (dim * temperature / (2 * _omega(temperature, dim)))


@pytest.mark.parametrize("dim", [2, 3])
def test_free_flights_diffuse_at_the_boltzmann_rate(dim):
    """DSMC's self-diffusion is the Boltzmann equation's: Enskog's first approximation times
    the higher Sonine factor (1.019 for spheres, 1.027 for disks) within 2.5 %. One quick run
    draws ±0.6 %, so this catches a wrong clock or a factor of the dimension; that the factor
    is not 1 is the slow test's."""
    ratio = _self_diffusion_over_first_sonine(dim, 30000 if dim == 3 else 50000, 30, 1)
    assert ratio == pytest.approx(theory.SELF_DIFFUSION_SONINE[dim], abs=0.025)
    assert theory.enskog_self_diffusion(1e-9, dim=dim, higher_sonine=True) == pytest.approx(
        theory.SELF_DIFFUSION_SONINE[dim] * theory.enskog_self_diffusion(1e-9, dim=dim)
    )


def test_displacements_refuse_continuous_noise():
    with pytest.raises(InvalidParameterError, match="straight free flights"):
        dsmc.homogeneous(
            100,
            2,
            0.9,
            collisions_per_particle=1,
            driving=edmd.WhiteNoise(1.0, 1.0),
            track_displacements=True,
        )
    kicked = dsmc.homogeneous(
        100,
        2,
        0.9,
        collisions_per_particle=2,
        driving=edmd.WhiteNoise(1.0, 1.0),
        kick_rate=3.0,
        track_displacements=True,
    )
    assert kicked.msd.shape == kicked.c.shape and kicked.msd[0] == 0 and kicked.msd[-1] > 0


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_self_diffusion_sonine_factor(dim):
    """Runs of 10⁵ particles (12 of spheres, 4 of disks): D over Enskog's first approximation
    is the converged Sonine series of docs/derivations/self_diffusion_sonine.py within 3
    standard errors plus 0.3 %, and above 1 by more than 3 of them. Measured: 1.0198 ± 0.0009
    (3D), 1.0278 ± 0.0029 (2D)."""
    seeds = range(10, 22) if dim == 3 else range(4)
    ratios = [_self_diffusion_over_first_sonine(dim, 100000, 40, seed) for seed in seeds]
    mean, err = np.mean(ratios), np.std(ratios, ddof=1) / np.sqrt(len(ratios))
    print(f"\n{dim}D: D/D_1 = {mean:.4f} ± {err:.4f}")
    assert abs(mean - theory.SELF_DIFFUSION_SONINE[dim]) < 3 * err + 0.003
    assert mean - 1 > 3 * err


# ------------------------------------------------------------------------------ rough particles


@pytest.mark.parametrize("dim", [2, 3])
def test_perfectly_rough_elastic_collisions_keep_energy_and_reach_equipartition(dim):
    """β = ε = 1 loses nothing: d T_tr + f T_rot stays (f = 1 in 2D, 3 in 3D) while the spins,
    started cold, take their share, T_rot = T_tr."""
    f = 1 if dim == 2 else 3
    run = dsmc.homogeneous(
        2000, dim, 1.0, collisions_per_particle=40, roughness=1.0, spin_temperature=0.3, seed=1
    )
    energy = dim * run.temperature + f * run.rotational_temperature
    assert np.allclose(energy, energy[0], rtol=1e-12, atol=0)
    assert run.temperature_ratio[0] == pytest.approx(0.3, rel=0.1)
    ratio, err = block_average(run.temperature_ratio[run.c >= 10], 5)
    assert abs(ratio - 1.0) < 4 * err + 0.005
    # and the smooth run has no spins to report
    smooth = dsmc.homogeneous(200, dim, 1.0, collisions_per_particle=1, seed=1)
    assert smooth.rotational_temperature is None and smooth.temperature_ratio is None


@pytest.mark.parametrize("dim", [2, 3])
def test_rough_limits_are_the_smooth_and_constant_models(dim):
    """β = −1 never touches the spins and moves the velocities exactly as the smooth run
    does; Walton's model with μ = 0 is smooth, and with a huge μ it is the constant β0."""
    kw = dict(collisions_per_particle=5, seed=4)
    smooth = dsmc.homogeneous(500, dim, 0.8, **kw)
    for model in (-1.0, edmd.Walton(friction=0.0, beta=0.5)):
        run = dsmc.homogeneous(500, dim, 0.8, roughness=model, **kw)
        assert np.array_equal(run.temperature, smooth.temperature)
        assert np.array_equal(run.a2, smooth.a2)
        assert np.all(run.rotational_temperature == run.rotational_temperature[0])
    constant = dsmc.homogeneous(500, dim, 0.8, roughness=0.5, **kw)
    sticking = dsmc.homogeneous(500, dim, 0.8, roughness=edmd.Walton(friction=1e12, beta=0.5), **kw)
    assert np.array_equal(constant.rotational_temperature, sticking.rotational_temperature)
    assert np.array_equal(constant.a11, sticking.a11)
    # and a finite μ slides some collisions: less exchange with the spins than β0 alone
    sliding = dsmc.homogeneous(500, dim, 0.8, roughness=edmd.Walton(friction=0.1, beta=0.5), **kw)
    assert not np.array_equal(constant.rotational_temperature, sliding.rotational_temperature)


@pytest.mark.parametrize("dim", [2, 3])
def test_rough_cooling_state_cools_at_the_two_temperature_rate(dim):
    """In the two-temperature cooling state both temperatures decay at the Maxwellian theory's
    rate per collision, (a_tt − a_tr r)/d (within 1.5 %; the distributions are not Gaussian,
    a2_rot ≈ 0.08 at ε = 0.9, β = 0.5), and the ratio stays below the theory's by 0.5–4 %
    (measured 2–3 %), as the engine's does (tests/test_rough.py)."""
    eps, beta = 0.9, 0.5
    r0 = theory.rough_hcs_temperature_ratio(eps, beta, dim)
    run = dsmc.homogeneous(
        10000,
        dim,
        eps,
        collisions_per_particle=30,
        roughness=beta,
        spin_temperature=r0,
        sample_every=0.5,
        seed=5,
    )
    keep = run.c >= 10
    zeta = theory.rough_hcs_cooling_rate_per_collision(eps, beta, dim)
    for temperature in (run.temperature, run.rotational_temperature):
        slope = -np.polyfit(run.c[keep], np.log(temperature[keep]), 1)[0]
        assert slope == pytest.approx(zeta, rel=0.015)
    ratio = run.temperature_ratio[keep].mean()
    assert 0.005 < 1 - ratio / r0 < 0.04
    assert 0.05 < run.a2_rotational[keep].mean() < 0.12


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [0.9, 0.8])
def test_cooling_state_a2_is_the_projects_dsmc_table(dim, eps):
    """The table of theory.sonine_a2_dsmc (VALIDATION.md §3, '±0.003 plus statistics') from
    this module: 2 × 10⁴ particles, 300 collisions per particle. Measured (seed 1, ε = 0.8):
    −0.0268 ± 0.0007 (2D, table −0.0295), −0.0140 ± 0.0006 (3D, table −0.0159)."""
    run = dsmc.homogeneous(20000, dim, eps, collisions_per_particle=300, seed=1)
    a2, err = block_average(run.after(20.0), 20)
    print(f"\nDSMC HCS {dim}D eps={eps}: a2 = {a2:.4f} ± {err:.4f}")
    assert abs(a2 - theory.sonine_a2_dsmc(eps, dim)) < 0.003 + 3 * err


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_white_noise_a2_against_first_sonine_theory(dim):
    """The white-noise limit (continuous noise, 2 × 10⁴ particles) at ε = 0.8: a2 is negative
    and lies 10–15 % beyond the first-Sonine value, as the cooling state's DSMC a2 lies beyond
    van Noije–Ernst's. Measured (seed 1): −0.0148 ± 0.0006 (2D; theory −0.0135), −0.0099 ±
    0.0005 (3D; −0.0087). Finite kicks (the engine's; K = 15 kicks per collision in 3D)
    shift it up: −0.0075 ± 0.0003 against the theory's −0.0074 with δ; with K = 5 the shift
    is the δ-correction's within 30 %."""
    run = dsmc.homogeneous(
        20000, dim, 0.8, collisions_per_particle=300, driving=edmd.WhiteNoise(1.0, 1.0), seed=1
    )
    a2, err = block_average(run.after(30.0), 20)
    first_sonine = theory.white_noise_a2(0.8, dim)
    print(f"\nDSMC white noise {dim}D: a2 = {a2:.4f} ± {err:.4f} (first Sonine {first_sonine:.4f})")
    assert abs(a2 / first_sonine - 1.15) < 0.15 + 3 * err / abs(first_sonine)
    # and not the cooling state's
    assert abs(a2 - theory.sonine_a2_dsmc(0.8, dim)) > 5 * err
    # finite kicks, 5 per collision: the shift of a2 from the white-noise limit is the theory's
    # δ-correction's within 30 % (measured: +0.0065 ± 0.0008 against +0.0069 in 2D,
    # +0.0038 ± 0.0007 against +0.0037 in 3D; seed 4 gave +0.0064 and +0.0045)
    kicked = dsmc.homogeneous(
        20000,
        dim,
        0.8,
        collisions_per_particle=300,
        driving=edmd.WhiteNoise(1.0, 1.0),
        kick_rate=dsmc.kick_rate(5.0, 1.0, 0.8, dim),
        seed=1,
    )
    b2, b2_err = block_average(kicked.after(30.0), 20)
    shift, shift_err = b2 - a2, math.hypot(err, b2_err)
    expected = theory.white_noise_a2(0.8, dim, 5.0) - first_sonine
    print(
        f"5 kicks per collision: a2 = {b2:.4f} ± {b2_err:.4f}, shift {shift:.4f} ({expected:.4f})"
    )
    assert abs(shift / expected - 1) < 0.3 + 3 * shift_err / expected
