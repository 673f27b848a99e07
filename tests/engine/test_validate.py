"""A checkpoint with well-formed arrays but values that mean nothing valid is refused with a
CheckpointError before any kernel sees it (issue 14, item 1): the kernels do no bounds checks,
so such a file used to crash the interpreter (exit 139) or hang it.

Corrupted files are loaded in a subprocess, so that a crash fails the test instead of killing
the suite.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import edmd
from edmd.engine import state as E
from edmd.engine.events import NO_EVENT
from edmd.engine.queue import ID, KEY, QOFF
from edmd.engine.validate import check_state

from conftest import engine_arrays

# ---------------------------------------------------------------- valid checkpoints pass


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("restitution", [1.0, 0.8, "tc"], ids=["elastic", "inelastic", "tc"])
def test_valid_checkpoints_pass(dim, restitution, tmp_path):
    model = edmd.restitution.TC(0.7, 1e-3) if restitution == "tc" else restitution
    state = edmd.State.random(n=300, dim=dim, packing_fraction=0.25 if dim == 2 else 0.15, seed=dim)
    # a short re-basing period, so that the files also see clocks and times after re-basings
    sim = edmd.Simulation(state, restitution=model, rebase_every=997)
    for step in range(4):
        if step % 2:
            sim.run(time=0.0371)  # a time stop: the engine time lies between two events
        else:
            sim.run(collisions=3000)  # 20 collisions per particle
        assert check_state(engine_arrays(sim), sim.n, sim.dim) is None
        sim.save(tmp_path / "c.npz")
        back = edmd.Simulation.load(tmp_path / "c.npz")
        assert back.collisions == sim.collisions and back.time == sim.time


def test_valid_rescaled_and_dense_checkpoints_pass(tmp_path):
    # velocity rescaling re-predicts every event; a dense lattice start has cells of one
    # diameter (no skin in 3D)
    sim = edmd.Simulation(
        edmd.State.random(n=256, dim=2, packing_fraction=0.6, seed=3),
        restitution=0.9,
        rescale_every=500,
    )
    sim.run(collisions=4000)
    assert check_state(engine_arrays(sim), sim.n, sim.dim) is None
    sim = edmd.Simulation(edmd.State.random(n=256, dim=3, packing_fraction=0.45, seed=3))
    sim.run(collisions=3000)
    assert check_state(engine_arrays(sim), sim.n, sim.dim) is None
    sim.save(tmp_path / "d.npz")
    edmd.Simulation.load(tmp_path / "d.npz")


# ---------------------------------------------------------------- corrupted checkpoints


def _base(dim=2, n=64, seed=6):
    """A small run in mid-flight, as a dict of its checkpoint arrays (and its metadata)."""
    sim = edmd.Simulation(
        edmd.State.random(n=n, dim=dim, packing_fraction=0.3, seed=seed), restitution=0.9
    )
    sim.run(collisions=40 * n)
    sim.run(time=0.01)
    meta = sim._meta()
    meta["extra"] = {}
    return {k: engine_arrays(sim)[k].copy() for k in E.NAMES}, meta


def _cell(a, i):
    c, stride = 0, 1
    for k in range(a["ncell"].shape[0]):
        c += int(a["cellc"][i, k]) * stride
        stride *= int(a["ncell"][k])
    return c


def _targets(a):
    """Entries that matter: b and c bucket members with collision partners, in different
    buckets and in cells at least two apart (so that swapping them breaks their cells)."""
    slot, n = a["hpos"][:, 0], a["P"].shape[0]
    members = [i for i in range(n) if slot[i] < 0 and a["evp"][i] >= 0]
    b = members[0]
    ncell0 = int(a["ncell"][0])
    for c in members[1:]:
        dx = abs(int(a["cellc"][c, 0]) - int(a["cellc"][b, 0]))
        if slot[c] != slot[b] and min(dx, ncell0 - dx) >= 2:
            break
    else:
        raise AssertionError("no second target: change the base run's seed")
    cells = [c for c in range(a["head"].shape[0]) if a["head"][c] >= 0]
    long_cell = next(c for c in cells if a["nxt"][a["head"][c]] >= 0)
    cur = int(a["queue"][1, 1])
    buckets = [q for q in range(cur, a["qhead"].shape[0]) if a["qhead"][q] >= 0]
    return b, c, cells, long_cell, buckets


def _swap(x, i, j):
    x[[i, j]] = x[[j, i]]


def corruptions(a):
    """(label, array, mutate, may_load): ways to corrupt every array of the table; ``may_load``
    marks the few results that are still a valid state (any count of periodic images, two
    particles' masses exchanged...), which need only load and run without a crash."""
    b, c, cells, long_cell, buckets = _targets(a)
    n, dim = a["P"].shape[0], a["box"].shape[0]
    h = int(a["head"][long_cell])
    last = h
    while a["nxt"][last] >= 0:
        last = int(a["nxt"][last])
    qh = int(a["qhead"][buckets[0]])

    def at(name, index, value):
        def f(d):
            d[name][index] = value

        return f

    def swap(name, i, j):
        return lambda d: _swap(d[name], i, j)

    out = []

    def add(name, mode, f, may_load=False):
        out.append((f"{name}:{mode}", name, f, may_load))

    add("P", "huge", at("P", (b, 0), 1e300))
    add("P", "negative", at("P", (b, 7), -1.0))
    add("P", "nan", at("P", (b, 3), np.nan))
    add("P", "swap", swap("P", b, c))
    add("P", "late-clock", at("P", (b, 6), a["fs"][E.T_NOW] + 1.0))
    for name, huge, neg in (("mass", 1e300, -1.0), ("tlast", 1e300, -5.0)):
        add(name, "huge", at(name, b, huge))
        add(name, "negative", at(name, b, neg))
        add(name, "nan", at(name, b, np.nan))
        add(name, "swap", swap(name, b, c), may_load=True)
    for name in ("ncoll", "burst"):
        add(name, "huge", at(name, b, 10**9))
        add(name, "negative", at(name, b, -1))
        add(name, "swap", swap(name, b, c), may_load=True)
    add("images", "huge", at("images", (b, 0), 10**15), may_load=True)
    add("images", "negative", at("images", (b, 0), -(10**15)), may_load=True)
    add("images", "swap", swap("images", b, c), may_load=True)
    add("order", "huge", at("order", b, n + 5))
    add("order", "negative", at("order", b, -1))
    add("order", "duplicate", at("order", b, a["order"][c]))
    add("order", "swap", swap("order", b, c), may_load=True)
    for name in ("box", "cellw"):
        add(name, "huge", at(name, 0, 1e300))
        add(name, "negative", at(name, 0, -a[name][0]))
        add(name, "nan", at(name, 0, np.nan))
        add(name, "swap", swap(name, 0, 1), may_load=True)  # a square box
    add("ncell", "huge", at("ncell", 0, 10**9))
    add("ncell", "negative", lambda d: d["ncell"].__imul__(-1))  # same product
    add("ncell", "swap", swap("ncell", 0, 1), may_load=True)
    add("cellc", "huge", at("cellc", (b, 0), 10**9))
    add("cellc", "negative", at("cellc", (b, 1), -1))
    add("cellc", "swap", swap("cellc", b, c))
    add("head", "huge", at("head", cells[0], 10**9))
    add("head", "negative", at("head", cells[0], -7))
    add("head", "swap", swap("head", cells[0], cells[-1]))
    add("head", "empty", at("head", long_cell, -1))
    for name, first in (("nxt", h), ("prv", int(a["nxt"][h]))):  # entries that are not -1
        add(name, "huge", at(name, b, 10**9))
        add(name, "negative", at(name, b, -7))
        add(name, "swap", swap(name, first, c))
    add("nxt", "cycle", at("nxt", last, h))
    add("evp", "huge", at("evp", b, 10**9))
    add("evp", "negative", at("evp", b, -2 * dim - 1))
    add("evp", "no-event", at("evp", b, NO_EVENT))
    add("evp", "self", at("evp", b, b))
    add("evp", "swap", swap("evp", b, c), may_load=True)
    add("evc", "huge", at("evc", b, 10**12))
    add("evc", "negative", at("evc", b, -5))
    add("evc", "swap", swap("evc", b, c), may_load=True)
    add("cand", "huge", at("cand", (b, 1), 1e9))
    add("cand", "negative", at("cand", (b, 1), -3.0))
    add("cand", "fraction", at("cand", (b, 1), 0.5))
    add("cand", "self", at("cand", (b, 1), float(b)))
    add("cand", "nan", at("cand", (b, 0), np.nan))
    add("cand", "swap", swap("cand", b, c), may_load=True)
    # a particle waiting for a crossing that keeps a candidate: its stamp is the candidate's
    kept = [i for i in range(n) if -2 * dim <= a["evp"][i] < 0 and a["cand"][i, 1] >= 0]
    if kept:
        x = kept[0]
        add("evc", "candidate", at("evc", x, a["ncoll"][int(a["cand"][x, 1])] + 1))
    add("queue", "huge", at("queue", (QOFF, ID), 1e9))
    add("queue", "negative", at("queue", (0, 0), -1.0))
    add("queue", "nan", at("queue", (QOFF, KEY), np.nan))
    add("queue", "swap", swap("queue", QOFF, QOFF + 1))
    add("queue", "size", at("queue", (0, 0), a["queue"][0, 0] + 1))
    add("queue", "width", at("queue", (1, 0), 0.0))
    add("queue", "bucket", at("queue", (1, 1), 1e9))
    add("hpos", "huge", at("hpos", (b, 1), 10**9))
    add("hpos", "negative", at("hpos", (b, 0), -a["qhead"].shape[0] - 5))
    add("hpos", "swap", swap("hpos", b, c))
    add("hpos", "cycle", at("hpos", (qh, 1), qh))
    add("qkey", "huge", at("qkey", b, 1e300), may_load=True)  # a later event
    add("qkey", "negative", at("qkey", b, -1e300))
    add("qkey", "nan", at("qkey", b, np.nan))
    add("qkey", "swap", swap("qkey", b, c), may_load=True)
    add("qhead", "huge", at("qhead", buckets[0], 10**9))
    add("qhead", "negative", at("qhead", buckets[0], -7))
    add("qhead", "swap", swap("qhead", buckets[0], buckets[-1]))
    add("fs", "huge", at("fs", E.T_NOW, 1e300))
    add("fs", "negative", at("fs", E.SCALE, -1.0))
    add("fs", "nan", at("fs", E.VIRIAL, np.nan))
    add("fs", "swap", swap("fs", E.MASS, E.DMIN))
    add("ist", "huge", at("ist", E.COLLISIONS, 10**15))
    add("ist", "negative", at("ist", E.EVENTS, -1))
    add("ist", "swap", swap("ist", E.COLLISIONS, E.EVENTS))
    add("params", "huge", at("params", 0, 1e300))
    add("params", "negative", at("params", 0, -0.5))
    add("params", "nan", at("params", 1, np.nan))
    add("params", "swap", swap("params", 0, 2), may_load=True)
    return out


def _write(path, arrays, meta):
    data = dict(arrays)
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    with open(path, "wb") as f:
        np.savez(f, **data)


_LOADER = textwrap.dedent("""
    import json, sys
    import edmd
    for path in sys.argv[1:]:
        print(json.dumps({"start": path}), flush=True)
        try:
            sim = edmd.Simulation.load(path)
        except edmd.CheckpointError as exc:
            print(json.dumps({"path": path, "refused": str(exc)}), flush=True)
            continue
        try:
            sim.run(collisions=500)
        except edmd.errors.EdmdError as exc:
            pass  # an error the run reports (e.g. a breakdown) is no crash
        print(json.dumps({"path": path, "ran": True}), flush=True)
""")


def load_in_subprocess(paths, timeout=300):
    """{path: result} of loading (and, if accepted, running) each file in a fresh interpreter;
    fails the test naming the file that crashed or hung it."""
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _LOADER, *map(str, paths)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env={**os.environ, "PYTHONFAULTHANDLER": "1"},
        )
    except subprocess.TimeoutExpired as exc:
        started = [
            json.loads(x)["start"]
            for x in (exc.stdout or b"").decode().splitlines()
            if '"start"' in x
        ]
        pytest.fail(f"loading hung (last file started: {started[-1] if started else None})")
    lines = [json.loads(x) for x in proc.stdout.splitlines()]
    if proc.returncode != 0:
        started = [x["start"] for x in lines if "start" in x]
        pytest.fail(
            f"loading {started[-1] if started else '?'} ended the interpreter with exit "
            f"{proc.returncode}:\n{proc.stderr[-2000:]}"
        )
    return {x["path"]: x for x in lines if "path" in x}


@pytest.mark.parametrize("dim", [2, 3])
def test_every_corrupted_array_is_refused_without_a_crash(dim, tmp_path):
    arrays, meta = _base(dim)
    assert check_state(arrays, meta["n"], dim) is None
    cases, paths = {}, []
    for label, name, mutate, may_load in corruptions(arrays):
        bad = {k: v.copy() for k, v in arrays.items()}
        mutate(bad)
        if np.array_equal(bad[name], arrays[name], equal_nan=True):
            assert may_load, f"{label} changes nothing"
            continue  # swapped equal entries (equal masses, a square box)
        path = tmp_path / f"{label.replace(':', '-')}.npz"
        _write(path, bad, meta)
        cases[str(path)] = (label, may_load)
        paths.append(path)
    results = load_in_subprocess(paths)
    accepted = [
        label
        for p, (label, may_load) in cases.items()
        if "refused" not in results[p] and not may_load
    ]
    assert not accepted, f"corrupted checkpoints accepted: {accepted}"
    for p, (label, _) in cases.items():
        if "refused" in results[p]:
            message = results[p]["refused"]
            assert "allow_pickle" not in message
            assert "cannot be continued" in message or "expected" in message, (label, message)


def test_messages_name_the_array():
    arrays, meta = _base(2)
    n = meta["n"]
    for name, index, value in (
        ("nxt", 3, 10**9),
        ("evp", 3, -99),
        ("order", 3, -1),
        ("head", 0, n),
        ("qhead", 0, n + 1),
        ("ist", 0, -1),
    ):
        bad = {k: v.copy() for k, v in arrays.items()}
        bad[name][index] = value
        problem = check_state(bad, n, 2)
        assert problem and f"'{name}'" in problem, (name, problem)
    bad = {k: v.copy() for k, v in arrays.items()}
    bad["ist"][E.COLLISIONS] = -3
    assert "collisions" in check_state(bad, n, 2) and "negative" in check_state(bad, n, 2)


def test_pickle_bearing_file_is_refused_without_suggesting_unsafe_loading(tmp_path):
    path = tmp_path / "p.npz"
    np.savez(path, meta=np.zeros(3, np.uint8), P=np.array([object()], dtype=object))
    with pytest.raises(edmd.CheckpointError) as err:
        edmd.Simulation.load(path)
    assert "allow_pickle" not in str(err.value) and "pickle" in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_random_corruptions_never_crash(dim, tmp_path):
    # random entries of random arrays set to random values of every kind: each file is refused
    # or still a state the engine runs; a change of an index list is always refused
    arrays, meta = _base(dim, n=100, seed=11)
    rng = np.random.default_rng(dim)
    strict = {"order", "cellc", "head", "nxt", "prv", "qhead"}
    values = (-(10**9), -7, -2, -1, 0, 1, 2, 10**9, np.nan, np.inf, -np.inf, 1e300, -1e300, 0.5)
    cases, paths = {}, []
    names = [k for k in E.NAMES if arrays[k].size]  # the cell scheme's lists are empty
    for t in range(600):
        name = names[rng.integers(len(names))]
        bad = {k: v.copy() for k, v in arrays.items()}
        x = bad[name].reshape(-1)
        for _ in range(rng.integers(1, 4)):
            i = rng.integers(x.shape[0])
            v = values[rng.integers(len(values))]
            if np.issubdtype(x.dtype, np.integer):
                if not np.isfinite(v):
                    v = rng.integers(-5, x.shape[0] + 5)
                info = np.iinfo(x.dtype)
                v = max(min(int(np.clip(v, -1e18, 1e18)), int(info.max)), int(info.min))
            x[i] = v
        if np.array_equal(bad[name], arrays[name], equal_nan=True):
            continue
        path = tmp_path / f"r{t}.npz"
        _write(path, bad, meta)
        cases[str(path)] = name
        paths.append(path)
    results = load_in_subprocess(paths, timeout=1200)
    missed = [name for p, name in cases.items() if name in strict and "refused" not in results[p]]
    assert not missed, f"changed index lists accepted: {missed}"


def test_neighbour_scheme_checkpoints_validate(tmp_path):
    """A checkpoint of the neighbour scheme passes; a list that is not symmetric, holds an
    index out of range or a cell-wall code where only rebuilds can be is refused."""
    import numpy as np

    import edmd

    state = edmd.State.random(300, 2, packing_fraction=0.3, seed=2)
    sim = edmd.Simulation(state, restitution=0.9, scheme="neighbours", shell=0.6)
    sim.run(collisions=3000)
    sim.run(time=0.01)
    path = tmp_path / "nb.ckpt"
    sim.save(path)
    again = edmd.Simulation.load(path)
    assert again.scheme == "neighbours" and again._nb.nbr.shape == sim._nb.nbr.shape
    with np.load(path) as f:
        good = dict(f)

    def refused(change, match):
        data = {k: v.copy() for k, v in good.items()}
        change(data)
        bad = tmp_path / "bad.ckpt"
        with open(bad, "wb") as f:
            np.savez(f, **data)
        with pytest.raises(edmd.CheckpointError, match=match):
            edmd.Simulation.load(bad)

    i = int(np.flatnonzero(good["count"] > 0)[0])
    refused(lambda d: d["nbr"].__setitem__((i, 0), 10**6), "outside")
    refused(lambda d: d["count"].__setitem__(i, d["nbr"].shape[1] + 1), "count")
    j = int(good["nbr"][i, 0])

    def one_sided(d):
        row = d["nbr"][j, : d["count"][j]]
        k = int(np.flatnonzero(row == i)[0])
        d["nbr"][j, k] = d["nbr"][j, d["count"][j] - 1]
        d["count"][j] -= 1

    refused(one_sided, "not")
    refused(lambda d: d["evp"].__setitem__(0, -1), "rebuild")
