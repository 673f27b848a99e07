import subprocess
import sys

import numpy as np
import pytest

import edmd


@pytest.fixture(params=[2, 3], ids=["2d", "3d"])
def dim(request):
    return request.param


def small_state(dim, n=None, eta=0.2, seed=0, **kw):
    n = n or (200 if dim == 2 else 250)
    return edmd.State.random(n=n, dim=dim, packing_fraction=eta, seed=seed, **kw)


def edmd_command(*args, cwd, code=0, timeout=120):
    """Run the ``edmd`` command (``python -m edmd.cli``) in ``cwd`` and assert it exits with
    ``code``; the completed process (its stdout and stderr as text)."""
    r = subprocess.run(
        [sys.executable, "-m", "edmd.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == code, r.stdout + r.stderr
    return r


def engine_arrays(sim) -> dict:
    """Every engine array of ``sim`` by its name in ``edmd.engine.state.NAMES`` (particles,
    cells, queue, the scalars ``fs``/``ist``: times, virial, dissipated energy, counters...).
    The engine state has no public accessor on purpose (its public form is the checkpoint);
    tests that must see all of it take it here, in one place."""
    return sim._a


def same_arrays(sim_a, sim_b):
    """True if two simulations hold bit-identical engine state: every engine array and
    scalar, nothing left out."""
    a, b = engine_arrays(sim_a), engine_arrays(sim_b)
    return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)


def rewrite_checkpoint(src, dst, change):
    """Copy the checkpoint ``src`` to ``dst`` with ``change(meta, data)`` applied to its
    metadata (a dict) and its arrays (a dict by name): how the tests write older formats and
    edited files."""
    import json

    with np.load(src) as f:
        data = dict(f)
    meta = json.loads(bytes(data["meta"]).decode())
    change(meta, data)
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    with open(dst, "wb") as f:
        np.savez(f, **data)


def drop_kept_momentum(meta, data):
    """Undo format 11 in a checkpoint being rewritten: no kept momentum (the last three
    reals)."""
    data["fs"] = data["fs"][:-3]
    meta["scalars"]["fs"] = meta["scalars"]["fs"][:-3]


def assert_resume_matches(cfg, tmp_path, total, part):
    """Run ``cfg`` (a config dict) to ``total`` collisions per particle in one go, and to
    ``part`` then resumed to ``total``: both directories' thermo tables must be equal. Returns
    the table's text."""
    from edmd.rundir import run as runner

    whole_dir, part_dir = str(tmp_path / "whole"), str(tmp_path / "part")
    cfg = {**cfg, "run": {**cfg.get("run", {}), "collisions_per_particle": total}}
    runner.run_directory(cfg, whole_dir, quiet=True)
    cfg["run"] = {**cfg["run"], "collisions_per_particle": part}
    runner.run_directory(cfg, part_dir, quiet=True)
    runner.resume_directory(part_dir, collisions_per_particle=total, quiet=True)
    with open(f"{whole_dir}/thermo.csv") as f, open(f"{part_dir}/thermo.csv") as g:
        a, b = f.read(), g.read()
    assert a == b
    return a


def collision_sequence(sim, collisions):
    """Run ``sim`` one collision at a time: the pairs (as sorted index tuples) and the times."""
    counts, pairs, times = sim.particle_collisions, [], []
    for _ in range(collisions):
        sim.run(collisions=1)
        new = sim.particle_collisions
        pairs.append(tuple(np.flatnonzero(new != counts)))
        times.append(sim.time)
        counts = new
    return pairs, np.array(times)


def both_schemes(request, monkeypatch):
    """Make ``Simulation(..., scheme="auto")`` take ``request.param`` (cells or neighbour
    lists), so that a test module runs every test under both schemes."""
    import edmd.simulation

    monkeypatch.setattr(edmd.simulation, "choose_scheme", lambda n, dim, eta: request.param)
    return request.param
