"""A freely cooling gas left unrescaled for many decades of temperature: the engine's running
energy sum and the total momentum lose their precision against the falling speeds unless they
are renewed (at re-basings). Without that, spheres at ε = 0.8 stopped as 'collapsed' after
about 190 collisions per particle (the energy sum read zero, so every collision looked like a
burst), and the round-off momentum, which does not cool, reached the thermal speed after 600:
the particles then crossed cells as one drifting block and the run stopped as idle."""

import numpy as np
import pytest

import edmd


def _drift(sim):
    v = sim.velocities
    return np.linalg.norm(v.mean(axis=0)) / np.sqrt(np.mean(np.sum(v * v, axis=1)))


@pytest.mark.parametrize("dim", [2, 3])
def test_cooling_without_rescaling_through_100_decades(dim):
    n = 200
    state = edmd.State.random(n=n, dim=dim, packing_fraction=0.01, seed=3)
    sim = edmd.Simulation(state, restitution=0.8)
    sim.run(collisions=100 * n)
    early = sim.counters
    per_collision = early.crossings / early.collisions
    sim.run(collisions=1000 * n)  # T falls to about 1e-100 (3D) or 1e-150 (2D)
    assert sim.translational_temperature < 1e-90
    assert _drift(sim) < 1e-8
    late = sim.counters
    late_per_collision = (late.crossings - early.crossings) / (late.collisions - early.collisions)
    assert late_per_collision == pytest.approx(per_collision, rel=0.3)


def test_a_moving_gas_keeps_its_momentum():
    """The momentum kept is the start's unless that is round-off: re-basings (every 2000
    collisions here) leave a gas given a flow its flow. (Cooling far while moving as a block
    is no use in a cell grid at rest: a particle crosses U/v_th more cells per collision.)"""
    n = 200
    state = edmd.State.random(n=n, dim=3, packing_fraction=0.01, seed=5)
    flow = np.array([0.3, -0.2, 0.1])
    moving = edmd.State(state.positions, state.velocities + flow, state.box)
    sim = edmd.Simulation(moving, restitution=0.8, rebase_every=2000)
    sim.run(collisions=40 * n)
    assert sim.counters.rebases >= 3
    assert sim.translational_temperature < 0.02
    assert sim.velocities.mean(axis=0) == pytest.approx(flow, rel=1e-12)


def test_version_10_checkpoints_load_and_keep_their_momentum(tmp_path):
    """Format 10 had no kept momentum: loading keeps the momentum the gas has by the rule of a
    new run (zero here: round-off), and the run goes on exactly as one that never stopped."""
    from conftest import drop_kept_momentum, rewrite_checkpoint

    st = edmd.State.random(100, 2, packing_fraction=0.2, seed=5)
    whole = edmd.Simulation(st, 0.9).run(collisions=3000)
    part = edmd.Simulation(st, 0.9).run(collisions=1000)
    part.save(tmp_path / "c.npz")

    def as_v10(meta, data):
        assert meta["version"] == 12 and meta["scalars"]["fs"][-3:] == [
            "momentum_x",
            "momentum_y",
            "momentum_z",
        ]
        meta["version"] = 10
        drop_kept_momentum(meta, data)

    rewrite_checkpoint(tmp_path / "c.npz", tmp_path / "v10.npz", as_v10)
    resumed = edmd.Simulation.load(tmp_path / "v10.npz")
    resumed.run(collisions=2000)
    assert np.array_equal(resumed.state.positions, whole.state.positions)
    assert np.array_equal(resumed.velocities, whole.velocities)
