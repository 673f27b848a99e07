"""edmd.moments: the kinetic temperature, a2 and the species grouping that the thermo log, the
analyses and the report share."""

import numpy as np
import pytest

from edmd import moments


def test_species_are_the_distinct_key_rows_in_sorted_order():
    diameters = np.array([1.4, 1.0, 1.4, 1.0, 1.0])
    masses = np.array([2.0, 1.0, 2.0, 1.0, 3.0])
    kinds, label, counts = moments.species_of(diameters, masses)
    assert kinds.tolist() == [[1.0, 1.0], [1.0, 3.0], [1.4, 2.0]]
    assert label.tolist() == [2, 0, 2, 0, 1]
    assert counts.tolist() == [2, 1, 2]
    # one key: the kinds of one column; each particle's kind reproduces its keys
    kinds1, label1, counts1 = moments.species_of(diameters)
    assert kinds1[:, 0].tolist() == [1.0, 1.4] and counts1.tolist() == [3, 2]
    assert np.array_equal(kinds[label], np.column_stack([diameters, masses]))


def test_temperature_and_a2_of_a_maxwellian():
    v = np.random.default_rng(3).normal(0.0, 2.0, (200_000, 3))
    assert moments.kinetic_temperature(v) == pytest.approx(4.0, rel=0.01)
    assert abs(moments.sonine_a2(v)) < 0.01
