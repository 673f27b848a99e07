"""The velocity–spin cumulant a11 of edmd.analysis.rotation against samples of known
correlation."""

import numpy as np
import pytest

from edmd.analysis.rotation import two_temperatures


@pytest.mark.parametrize("dim", [2, 3])
def test_a11_vanishes_for_independent_gaussians_and_not_for_correlated_ones(dim):
    rng = np.random.default_rng(3)
    n, f = 200_000, (1 if dim == 2 else 3)
    v = rng.normal(size=(n, dim))
    w = rng.normal(size=(n, f))
    independent = two_temperatures(v, w, 1.0, 0.4)
    assert abs(independent.a11) < 0.02
    assert abs(independent.a2_tr) < 0.02 and abs(independent.a2_rot) < 0.05
    # spins that grow with the speed: ω = |v| × a unit-variance Gaussian → ⟨v² ω²⟩ = ⟨v⁴⟩⟨g²⟩
    speed = np.linalg.norm(v, axis=1)[:, None]
    correlated = two_temperatures(v, w * speed, 1.0, 0.4)
    # ⟨v⁴⟩/⟨v²⟩² − 1 for a d-dimensional Gaussian is 2/d
    assert correlated.a11 == pytest.approx(2.0 / dim, abs=0.03)
