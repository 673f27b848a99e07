"""State input limits (issue 14): complex numbers are refused, not truncated with a warning."""

import warnings

import numpy as np
import pytest

import edmd
from edmd.errors import InvalidStateError


def _args(**change):
    a = dict(positions=[[0.0, 0.0], [3.0, 3.0], [6.0, 6.0]], velocities=np.zeros((3, 2)), box=10.0)
    a.update(change)
    return a


@pytest.mark.parametrize(
    "name, value",
    [
        ("positions", np.zeros((3, 2)) + 0j),  # even with no imaginary part: the type is wrong
        ("velocities", [[1j, 0], [0, 0], [0, 0]]),
        ("box", 10 + 0j),
        ("diameters", 1 + 1j),
        ("masses", np.ones(3, np.complex64)),
    ],
)
def test_complex_numbers_are_refused(name, value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way either
        with pytest.raises(InvalidStateError, match=f"{name} must be real.*np.real"):
            edmd.State(**_args(**{name: value}))


def test_complex_and_non_numeric_arguments_of_random_are_refused():
    with pytest.raises(InvalidStateError, match="packing_fraction must be real"):
        edmd.State.random(10, packing_fraction=0.3 + 0j)
    with pytest.raises(InvalidStateError, match="box must be real"):
        edmd.State.random(10, box=[20j, 20])
    with pytest.raises(InvalidStateError, match="packing_fraction must be numeric"):
        edmd.State.random(10, packing_fraction="a lot")
    assert edmd.State.random(10, packing_fraction=np.float32(0.1), seed=1).n == 10


# ---------------------------------------------------------------- systems larger than the machine
# (issue 14, item 5: State.random(n=10**8) grew past 8 GiB over minutes, n = 10**11 was a raw
# MemoryError)

from edmd.engine import validate  # noqa: E402


def test_a_system_far_beyond_any_machine_is_refused_at_once():
    import time

    t = time.perf_counter()
    with pytest.raises(InvalidStateError, match=r"needs about .* GiB .* available.*allow_large"):
        edmd.State.random(n=10**11, dim=2, packing_fraction=0.3)
    assert time.perf_counter() - t < 1.0


@pytest.fixture
def small_machine(monkeypatch):
    """A machine with 1 MiB free (about 5000 particles' worth)."""
    monkeypatch.delenv(validate.ALLOW_LARGE_ENV, raising=False)
    monkeypatch.setattr(validate, "available_memory", lambda: (1 << 20, "a test's limit"))


def test_state_random_beyond_the_memory_is_refused_unless_allowed(small_machine, monkeypatch):
    with pytest.raises(InvalidStateError, match=r"n=20000.*1 MiB|n=20000.*0.000977 GiB"):
        edmd.State.random(n=20000, dim=2, packing_fraction=0.3)
    # a lattice start melts in a Simulation: allow_large lets both through
    state = edmd.State.random(
        n=20000, dim=2, packing_fraction=0.5, seed=1, melt=0.2, allow_large=True
    )
    assert state.n == 20000
    monkeypatch.setenv(validate.ALLOW_LARGE_ENV, "1")
    assert edmd.State.random(n=20000, dim=3, packing_fraction=0.2, seed=1).n == 20000


def test_simulation_beyond_the_memory_is_refused_unless_allowed(monkeypatch):
    monkeypatch.delenv(validate.ALLOW_LARGE_ENV, raising=False)
    state = edmd.State.random(n=20000, dim=2, packing_fraction=0.3, seed=2)
    monkeypatch.setattr(validate, "available_memory", lambda: (1 << 20, "a test's limit"))
    with pytest.raises(
        edmd.errors.InvalidParameterError,
        match=r"Simulation of 20000 particles in 2D needs about .*EDMD_ALLOW_LARGE",
    ):
        edmd.Simulation(state)
    monkeypatch.setenv(validate.ALLOW_LARGE_ENV, "1")
    assert edmd.Simulation(state).n == 20000


def test_the_estimate_covers_the_engine_table():
    # 2D: about 200 B per particle of engine arrays (the table), plus the build's temporaries
    n = 10**6
    per = validate.engine_bytes(n, 2, n) / n
    assert 190 < per < 215
    assert validate.simulation_bytes(n, 3, n) > validate.engine_bytes(n, 3, n)
    have = validate.available_memory()
    assert have is None or have[0] > 0
