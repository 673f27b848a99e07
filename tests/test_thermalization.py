"""Relaxation criteria and thermalization time: synthetic checks and real edmd runs."""

import dataclasses
import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from edmd.analysis import theory  # noqa: E402
from edmd.analysis.thermalization import (A2_SE_COEFFICIENT, boltzmann_h,  # noqa: E402
                                          relaxation_criteria, sonine_a2,
                                          thermalization_study, thermalization_time)
from edmd.errors import InvalidParameterError  # noqa: E402


def _equal_speed(rng, s, n, d):
    u = rng.normal(size=(s, n, d))
    return u / np.linalg.norm(u, axis=2, keepdims=True)


def test_criteria_of_equal_speeds_and_of_gaussians(dim):
    rng = np.random.default_rng(0)
    s, n = 60, 1000
    eq = _equal_speed(rng, 4, n, dim)
    gauss = rng.normal(size=(s, n, dim))
    # equal speeds: a2 = −2/(d+2) (up to the tiny centre-of-mass shift); component kurtosis of a
    # uniform direction: 3/2 in 2D, 9/5 in 3D
    a2 = sonine_a2(eq)
    np.testing.assert_allclose(a2, -2 / (dim + 2), atol=0.01)
    cr = relaxation_criteria(np.concatenate([eq, gauss]), np.arange(s + 4.0), np.arange(s + 4.0))
    np.testing.assert_allclose(cr.kurtosis[:4], 1.5 if dim == 2 else 1.8, atol=0.05)
    assert np.all(cr.delta_h[:4] > 1.0)
    assert np.all(cr.reduced_chi2[:4] > 10)
    g = slice(4, None)
    # Gaussian snapshots: a2 scatters with the documented per-snapshot SE A/√N around ≈ 0
    assert cr.a2_err == pytest.approx(A2_SE_COEFFICIENT[dim] / math.sqrt(n))
    assert 0.75 < np.std(cr.a2[g]) / cr.a2_err < 1.3
    assert abs(np.mean(cr.a2[g])) < 4 * cr.a2_err / math.sqrt(s)
    assert abs(np.mean(cr.kurtosis[g]) - 3.0) < 4 * cr.kurtosis_err / math.sqrt(s)
    # ΔH is bias-corrected: ≈ 0 on average, small spread
    assert abs(np.mean(cr.delta_h[g])) < 0.003
    assert np.std(cr.delta_h[g]) < 0.01
    assert abs(np.mean(cr.reduced_chi2[g]) - 1.0) < 0.15
    assert cr.a2_equilibrium == pytest.approx(theory.sonine_a2_finite_n(n, dim))


def test_a2_standard_error_coefficient_matches_simulation_of_independent_samples(dim):
    rng = np.random.default_rng(1)
    n = 500
    a2 = sonine_a2(rng.normal(size=(3000, n, dim)))
    assert np.std(a2) * math.sqrt(n) == pytest.approx(A2_SE_COEFFICIENT[dim], rel=0.06)


def test_boltzmann_h_single_snapshot_returns_floats():
    rng = np.random.default_rng(2)
    h, h_mb, dh = boltzmann_h(rng.normal(size=(2000, 2)))
    assert isinstance(dh, float) and abs(dh) < 0.02
    assert h == pytest.approx(h_mb, abs=0.05)
    # MB value in reduced units is close to the continuum −(d/2) ln(2π e)
    assert h_mb == pytest.approx(-math.log(2 * math.pi * math.e), abs=0.02)


def test_thermalization_time_definition():
    rng = np.random.default_rng(3)
    n = 1000
    v = rng.normal(size=(8, n, 2))
    cr = relaxation_criteria(v, np.arange(8) * 0.5, np.arange(8) * 0.25)
    se = cr.a2_err
    a2 = cr.a2_equilibrium + se * np.array([-15.0, -8.0, -2.0, 0.5, 3.5, -1.0, 0.0, 2.0])
    cr = dataclasses.replace(cr, a2=a2)
    # the default hold window (5 collisions per particle) is longer than this record
    assert not thermalization_time(cr).found
    th = thermalization_time(cr, hold=None)      # k = 3: the excursion at index 4 resets it
    assert th.found and th.index == 5 and not th.leaves_later
    assert th.collisions_per_particle == 1.25 and th.time == 2.5
    assert th.resolution == 0.25 and th.stayed_for == pytest.approx(0.5)
    assert th.half_width == pytest.approx(3 * se)
    assert thermalization_time(cr, hold=0.5).index == 5
    short = thermalization_time(cr, hold=0.25)   # in band at 2 and 3: enough for this window
    assert short.index == 2 and short.leaves_later
    th4 = thermalization_time(cr, band=4.0, hold=None)
    assert th4.index == 2
    th_abs = thermalization_time(cr, half_width=9 * se, hold=None)
    assert th_abs.index == 1 and th_abs.band == pytest.approx(9.0)
    out = thermalization_time(dataclasses.replace(cr, a2=a2[::-1]), hold=None)
    assert not out.found and math.isnan(out.collisions_per_particle)
    with pytest.raises(InvalidParameterError):
        thermalization_time(cr, band=-1)
    with pytest.raises(InvalidParameterError):
        thermalization_time(cr, hold=-1.0)
    fig, ax = plt.subplots()
    assert th.plot(ax) is ax
    for which in ("kurtosis", "H", "chi2"):
        cr.plot(ax, which=which)
    plt.close(fig)


def test_thermalization_study_2d_equal_speed_start():
    """2D, N = 1000, η = 0.1 from all speeds equal: a2 follows the Boltzmann relaxation
    (VALIDATION: −0.26, −0.12, −0.05 at c = 2, 4, 6) and the thermalization time lies in
    3–15 collisions per particle; in Enskog mean free times it is about the same number."""
    seeds = [0, 1, 2, 3]
    st = thermalization_study([0.1], 1000, 2, seeds, keep_criteria=True)
    per_seed = st.per_seed_collisions[0]
    assert st.n_found[0] == len(seeds)
    assert 3.0 < st.thermalization_collisions[0] < 15.0
    assert np.sum((per_seed > 3.0) & (per_seed < 15.0)) >= 3
    crits = st.criteria[0]
    c = crits[0].collisions_per_particle
    mean_a2 = np.mean([cr.a2 for cr in crits], axis=0)
    tol = 3 * crits[0].a2_err / math.sqrt(len(seeds)) + 0.02   # statistics + DSMC vs MD
    for cc, ref in ((2.0, -0.26), (4.0, -0.12), (6.0, -0.05)):
        assert mean_a2[np.argmin(np.abs(c - cc))] == pytest.approx(ref, abs=tol)
    assert mean_a2[0] == pytest.approx(-0.5, abs=1e-9)
    # the measured collision rate is Enskog's, so time/t_E ≈ collisions per particle
    assert st.measured_mean_free_time[0] == pytest.approx(st.enskog_mean_free_time[0], rel=0.05)
    assert st.ratio_to_enskog[0] == pytest.approx(st.thermalization_collisions[0], rel=0.1)
    assert st.ratio_to_enskog_err[0] > 0
    fig, ax = plt.subplots()
    assert st.plot(ax) is ax
    plt.close(fig)
    assert "criteria" in st.to_dict()


def test_thermalization_study_3d():
    st = thermalization_study([0.1], 1000, 3, [0, 1, 2], duration=20.0)
    assert st.n_found[0] == 3
    assert 2.0 < st.thermalization_collisions[0] < 12.0
