"""The engine state's table and named groups, absolute run targets, and the checkpoint paths
that the table drives."""

import numpy as np
import pytest

import edmd
from edmd.engine import state as E

from conftest import engine_arrays, rewrite_checkpoint, same_arrays, small_state


def test_groups_cover_the_table_in_order():
    # each group's members are the table's rows of that group, in the same order (groups()
    # relies on it), and every array of a Simulation is in the table
    members = {
        g: [f.name for f in E.FIELDS if f.group is g]
        for g in (E.Particles, E.Grid, E.Events, E.Calendar, E.Scalars, E.Model, E.Walls, E.Drive)
    }
    assert len(members[E.Particles]) == len(E.Particles._fields)
    assert members[E.Particles] == list(E.Particles._fields)
    # + the derived skin, period and |g|, the walls and the shear's γ̇ L_y
    assert members[E.Grid] == list(E.Grid._fields)[:-5]
    # + the shared clock (the scalars' fs) and the derived "moving"
    assert members[E.Walls] == ["wall_" + f for f in E.Walls._fields[:-2]]
    assert members[E.Drive] == ["kick_params", "kick_work", "kicks", "engine_of", "rng"]
    assert len(E.Drive._fields) == 5
    assert len(members[E.Events]) == len(E.Events._fields) == 4
    assert members[E.Calendar] == list(E.Calendar._fields)
    assert members[E.Model] == ["params", "roughness"]
    assert E.Model._fields == ("kind", "params", "roughness", "drive")
    sim = edmd.Simulation(small_state(2, n=50))
    assert set(engine_arrays(sim)) == set(E.NAMES)
    for group in (
        sim._par,
        sim._grid,
        sim._ev,
        sim._cal,
        sim._sc,
        sim._grid.walls,
        sim._model.drive,
    ):
        for member in group:
            if isinstance(member, np.ndarray) and member is not sim._grid.period:
                # views of the same arrays
                assert any(member is engine_arrays(sim)[k] for k in E.NAMES)


def test_allocate_follows_the_table():
    a = E.allocate(10, 3, 64)
    assert a["P"].shape == (10, 8) and a["P"].ctypes.data % 64 == 0
    assert a["queue"].shape == (10 + 3, 2) and a["queue"].ctypes.data % 64 == 0
    assert a["head"].shape == (64,) and np.all(a["head"] == -1)
    assert np.all(a["tlast"] == -np.inf)
    assert a["fs"].shape == (len(E.REALS),) and a["ist"].shape == (len(E.COUNTS),)
    assert "'head'" in E.check_arrays(a, 10, 3)  # the grid says 0 cells, not 64
    a["ncell"][:] = 4
    assert E.check_arrays(a, 10, 3) is None
    a["evc"] = a["evc"].astype(np.int32)
    assert "'evc'" in E.check_arrays(a, 10, 3)
    del a["hpos"]
    assert "hpos" in E.check_arrays(a, 10, 3)


def test_scalar_names_match_their_indices():
    for names, first in ((E.REALS, E.T_NOW), (E.COUNTS, E.COLLISIONS)):
        assert first == 0 and len(set(names)) == len(names)
    assert E.REALS[E.TRUE_NOW] == "true_now" and E.REALS[E.DMIN] == "dmin"
    assert E.COUNTS[E.STALE] == "stale" and E.COUNTS[E.IDLE] == "idle"


def test_run_until_is_the_same_trajectory_as_run(dim):
    state = small_state(dim, seed=5)
    rel = edmd.Simulation(state, restitution=0.9)
    rel.run(collisions=700).run(time=0.25)
    ab = edmd.Simulation(state, restitution=0.9)
    ab.run_until(collisions=300).run_until(collisions=700)
    t_target = ab.time + 0.25
    ab.run_until(time=t_target)
    assert ab.time == t_target
    assert same_arrays(rel, ab)
    before = ab.collisions
    ab.run_until(collisions=100)  # already passed: nothing happens
    ab.run_until(time=0.0)
    assert ab.collisions == before and ab.time == t_target
    # whichever comes first
    ab.run_until(collisions=before + 10, time=1e9)
    assert ab.collisions == before + 10


@pytest.mark.parametrize(
    "kw,match",
    [
        ({}, "collisions= or time="),
        ({"collisions": -1}, "non-negative"),
        ({"time": float("nan")}, "finite"),
        ({"time": "soon"}, "number"),
    ],
)
def test_run_until_rejects_bad_targets(kw, match):
    sim = edmd.Simulation(small_state(2, n=30))
    with pytest.raises(edmd.InvalidParameterError, match=match):
        sim.run_until(**kw)


def _rewrite_meta(src, dst, change):
    rewrite_checkpoint(src, dst, lambda meta, data: change(meta))


def test_version_4_checkpoints_continue_exactly(tmp_path):
    # version 4 had the same arrays, without the scalars' names in the metadata
    sim = edmd.Simulation(small_state(2, seed=8), restitution=edmd.TC(0.85, 1e-4))
    sim.run(collisions=1500)
    sim.save(tmp_path / "now.ckpt")

    def as_v4(meta):
        meta["version"] = 4
        del meta["scalars"]

    _rewrite_meta(tmp_path / "now.ckpt", tmp_path / "v4.ckpt", as_v4)
    old = edmd.Simulation.load(tmp_path / "v4.ckpt")
    assert same_arrays(sim, old)
    sim.run(collisions=1000)
    old.run(collisions=1000)
    assert same_arrays(sim, old)


def test_checkpoints_with_other_scalars_or_bad_settings_are_refused(tmp_path):
    sim = edmd.Simulation(small_state(2, n=40))
    sim.save(tmp_path / "now.ckpt")

    def reorder(meta):
        meta["scalars"]["fs"] = meta["scalars"]["fs"][::-1]

    _rewrite_meta(tmp_path / "now.ckpt", tmp_path / "other.ckpt", reorder)
    with pytest.raises(edmd.CheckpointError, match="incompatible"):
        edmd.Simulation.load(tmp_path / "other.ckpt")

    def bad_setting(meta):
        meta["rebase_every"] = -5

    _rewrite_meta(tmp_path / "now.ckpt", tmp_path / "bad.ckpt", bad_setting)
    with pytest.raises(edmd.CheckpointError, match="rebase_every"):
        edmd.Simulation.load(tmp_path / "bad.ckpt")

    def no_setting(meta):
        del meta["collapse_rel_dt"]

    _rewrite_meta(tmp_path / "now.ckpt", tmp_path / "none.ckpt", no_setting)
    with pytest.raises(edmd.CheckpointError, match="collapse_rel_dt"):
        edmd.Simulation.load(tmp_path / "none.ckpt")
