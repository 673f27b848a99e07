"""The sinusoidally vibrating wall (edmd.SinusoidalWall, edmd.engine.walls.sine_wall_time):
against the brute-force oracle (dense sampling and bisection of the particle–wall distance),
with and without gravity, across re-basings of the time origin; energy books; particles
riding or grazing the wall; exact resumes and old checkpoints; the errors; configs; walls in
GSD frames; a vibrated bed (≈ 3 s)."""

import json
import math

import numpy as np
import pytest

import edmd
from edmd import boundary, reference
from edmd.engine import gravity as engine_gravity
from edmd.engine import state as engine_state
from edmd.engine import walls as engine_walls
from edmd.errors import InvalidParameterError, InvalidStateError
from edmd.io import config as _config


def test_codes_agree_with_engine():
    assert edmd.SinusoidalWall(0.1, 1.0).lower()[0] == engine_walls.KIND_SINUSOIDAL
    assert engine_walls.KIND_SINUSOIDAL == engine_gravity.SINUSOIDAL
    assert boundary.N_WALL_PARAMS == engine_state.WALL_PARAMS


def _shifted_state(n, dim, axis, room, seed, packing_fraction=0.2):
    """A random state placed clear of a wall band of width ``room`` at both ends of ``axis``
    (for walls that start inside the box)."""
    st = edmd.State.random(n, dim, packing_fraction=packing_fraction, seed=seed, walls="xyz"[axis])
    pos, box = st.positions.copy(), st.box.copy()
    pos[:, axis] += room
    box[axis] += 2 * room
    return edmd.State(pos, st.velocities, box, st.diameters, st.masses)


def _clear_of_walls(sim):
    """Every centre at least its radius inside each wall where that wall is now."""
    s = sim.state
    r = 0.5 * s.diameters
    for k in sim.boundaries.axes(s.dim):
        low = sim.boundaries.wall(k, False).offset(sim.time)
        high = s.box[k] - sim.boundaries.wall(k, True).offset(sim.time)
        x = s.positions[:, k]
        assert np.all(x >= low + r - 1e-9) and np.all(x <= high - r + 1e-9)


ORACLE_CASES = [
    # dim, boundaries, gravity, rebase_every
    (2, {"y": (edmd.SinusoidalWall(0.4, 3.0, 0.9), edmd.Wall())}, None, None),
    (
        2,
        {"y": (edmd.SinusoidalWall(0.3, 4.0, 1.0), edmd.SinusoidalWall(0.2, 2.5, 0.8))},
        (0.0, -1.0),
        7,
    ),
    (
        2,
        {"x": edmd.Wall(0.9), "y": (edmd.SinusoidalWall(0.3, 4.0, 0.9), edmd.Wall())},
        (0.0, -1.0),
        None,
    ),
    (3, {"z": (edmd.SinusoidalWall(0.3, 5.0, 0.9), edmd.Wall(0.9))}, (0.0, 0.0, -2.0), 11),
    (
        3,
        {
            "x": edmd.Wall(),
            "z": (edmd.SinusoidalWall(0.3, 5.0, 0.95), edmd.SinusoidalWall(0.1, 9.0, 0.7)),
        },
        None,
        None,
    ),
]


@pytest.mark.parametrize("dim,spec,g,rebase", ORACLE_CASES)
def test_sinusoidal_walls_match_oracle(dim, spec, g, rebase):
    """The engine's bounded search and the oracle's dense sampling find the same hits: the
    same trajectory over 120 collisions (positions and velocities within 1e-8), the same hits,
    momentum and work per wall, also when the time origin is re-based every few collisions
    (the wall's phase follows the true time)."""
    st = edmd.State.random(
        24 if dim == 2 else 40,
        dim,
        packing_fraction=0.3 if dim == 2 else 0.15,
        seed=11,
        walls="".join(spec),
    )
    kw = {} if rebase is None else {"rebase_every": rebase}
    sim = edmd.Simulation(st, 0.95, boundaries=spec, gravity=g, **kw).run(collisions=120)
    ref = reference.run(st, 0.95, collisions=120, boundaries=spec, gravity=g)
    if rebase:
        assert sim.counters.rebases >= 10
    assert sim.time == pytest.approx(ref.time, rel=1e-10)
    assert np.allclose(sim.state.positions, ref.state.positions, rtol=0, atol=1e-8)
    assert np.allclose(sim.state.velocities, ref.state.velocities, rtol=0, atol=1e-8)
    counts = np.zeros((dim, 2), np.int64)
    np.add.at(counts, (ref.wall_hits[:, 1], ref.wall_hits[:, 2]), 1)
    assert np.array_equal(sim.wall_hits, counts)
    moving = [
        (k, u)
        for k in range(dim)
        for u in (0, 1)
        if isinstance(edmd.Boundaries(**spec).wall(k, bool(u)), edmd.SinusoidalWall)
    ]
    assert sum(counts[k, u] for k, u in moving) >= 10  # the moving walls took part
    assert np.allclose(sim.wall_impulse, ref.wall_impulse, rtol=0, atol=1e-8)
    assert np.allclose(sim.wall_work, ref.wall_work, rtol=0, atol=1e-8)
    _clear_of_walls(sim)


def test_a_wall_that_starts_inside_the_box_matches_oracle():
    """(The other tests start the walls at their faces, the default phase 0.) Phase π/2: the
    wall starts at A, moving inwards at its peak speed."""
    spec = {
        "y": (
            edmd.SinusoidalWall(0.25, 3.0, 0.9, math.pi / 2),
            edmd.SinusoidalWall(0.2, 2.0, 1.0, 2.5),
        )
    }
    st = _shifted_state(24, 2, 1, 0.5, seed=3, packing_fraction=0.3)
    sim = edmd.Simulation(st, 0.95, boundaries=spec).run(collisions=120)
    ref = reference.run(st, 0.95, collisions=120, boundaries=spec)
    assert np.allclose(sim.state.positions, ref.state.positions, rtol=0, atol=1e-8)
    assert sim.wall_hits.sum() == ref.wall_hits.shape[0] > 15
    _clear_of_walls(sim)


@pytest.mark.parametrize("g", [None, (0.0, -1.0)])
def test_energy_books_close(g):
    """Energy now = at the start + what the walls put in − what collisions lost (kinetic, plus
    potential under gravity), to round-off."""
    st = edmd.State.random(300, 2, packing_fraction=0.1, seed=4, walls="y")
    spec = {"y": (edmd.SinusoidalWall(0.3, 5.0, 0.9), edmd.Wall(0.95))}
    sim = edmd.Simulation(st, 0.95, boundaries=spec, gravity=g)
    e0 = st.kinetic_energy + sim.potential_energy
    sim.run(collisions=20_000)
    books = e0 + sim.wall_work.sum() - sim.dissipated_energy
    assert sim.state.kinetic_energy + sim.potential_energy == pytest.approx(books, rel=1e-11)
    assert sim.wall_hits[1, 0] > 300
    assert sim.wall_impulse[1, 0] > 0
    _clear_of_walls(sim)


def _lone_particles(heights, vy, box=(10.0, 10.0)):
    """Two particles above a floor: at heights ``heights`` (centre minus radius), vertical
    velocities ``vy``, far apart."""
    pos = np.array([[2.5, 0.5 + heights[0]], [7.5, 0.5 + heights[1]]])
    vel = np.array([[0.0, vy[0]], [0.0, vy[1]]])
    return edmd.State(pos, vel, np.array(box))


def test_a_particle_riding_the_wall_does_not_stall(tmp_path):
    """Γ = A ω² / g < 1 and an inelastic floor: a particle put on it at rest bounces ever lower
    and ends up riding it (a chattering sequence that would take infinitely many hits in a
    finite time). The run goes on: a contact closing slower than the wall accelerates is hit
    at most every 10⁻⁵ of a period, and the particle never gets behind the wall."""
    wall = edmd.SinusoidalWall(0.1, 2.0, 0.5)  # Γ = 0.4
    st = _lone_particles((0.0, 0.3), (0.0, 0.0))
    sim = edmd.Simulation(st, boundaries={"y": (wall, edmd.Wall())}, gravity=(0.0, -1.0))
    period = 2 * math.pi / wall.angular_frequency
    sim.run(time=0.5 * period)
    assert sim.time == pytest.approx(0.5 * period)
    assert sim.counters.events < 1 / engine_walls.SINE_MIN_STEP
    _clear_of_walls(sim)
    # riding: it moves with the wall, just clear of it
    assert sim.velocities[0, 1] == pytest.approx(wall.velocity(sim.time), abs=1e-3)
    assert sim.state.positions[0, 1] - 0.5 - wall.offset(sim.time) < 1e-6
    sim.save(tmp_path / "r.npz")  # the checkpoint check accepts the rider
    edmd.Simulation.load(tmp_path / "r.npz").run(time=0.1)


def test_grazing_particles_do_not_hang():
    """Particles that just touch the wall's crest (tangent to its band of reach) or float
    inside the band at the wall's speed: the search ends, with or without gravity."""
    wall = edmd.SinusoidalWall(0.2, 3.0, 1.0)
    # at the band's top, at rest: the wall's crest touches it tangentially every period
    st = _lone_particles((0.4, 0.4 - 1e-15), (0.0, 0.0))
    sim = edmd.Simulation(st, boundaries={"y": (wall, edmd.Wall())})
    sim.run(time=10.0)
    _clear_of_walls(sim)
    # inside the band, moving as slowly as the wall: many steps per prediction (re-checks)
    st = _lone_particles((0.05, 0.2), (0.01, -0.01))
    sim = edmd.Simulation(st, boundaries={"y": (wall, edmd.Wall())}, gravity=(0.0, -0.01))
    sim.run(time=30.0)
    assert sim.wall_hits[1, 0] > 3
    assert sim.counters.events < 100_000
    _clear_of_walls(sim)


@pytest.mark.parametrize(
    "h0,hv,ha", [(1.2, -0.01, 0.0), (0.9, 0.3, -1.0), (0.899, 0.0, 0.0), (0.85, 0.001, 0.0)]
)
def test_a_search_cut_into_re_checks_finds_the_same_hit(h0, hv, ha):
    """A search that runs out of steps returns where it got to (no hit before); searching on
    from there, as the re-check event does, finds the hit one long search finds."""
    params = np.array([1.0, 0.2, 3.0, 0.0])
    clock = np.zeros(len(engine_state.REALS))
    clock[engine_state.BASE], clock[engine_state.SCALE] = 0.3, 1.0
    whole, hit = engine_walls.sine_wall_time(h0, hv, ha, 0.5, params, clock, 0.1, np.inf, 10_000)
    assert hit and 0 < whole < np.inf
    done, parts = 0.0, 0
    while True:
        h, v = h0 + hv * done + 0.5 * ha * done**2, hv + ha * done
        tau, hit = engine_walls.sine_wall_time(h, v, ha, 0.5, params, clock, 0.1 + done, np.inf, 1)
        done += tau
        parts += 1
        if hit:
            break
    assert parts > 1
    assert done == pytest.approx(whole, rel=1e-9, abs=1e-12)


def test_resumes_bit_identically(tmp_path):
    """The wall's phase follows the true time, which the checkpoint keeps: a resumed run is
    the uninterrupted one, re-basings and all."""
    st = edmd.State.random(200, 2, packing_fraction=0.15, seed=4, walls="y")
    kw = {
        "boundaries": {"y": (edmd.SinusoidalWall(0.3, 4.0, 0.9), edmd.Wall())},
        "gravity": (0, -1.0),
        "rebase_every": 1000,
    }
    whole = edmd.Simulation(st, 0.9, **kw).run(collisions=9000)
    part = edmd.Simulation(st, 0.9, **kw).run(collisions=4000)
    part.save(tmp_path / "c.npz")
    resumed = edmd.Simulation.load(tmp_path / "c.npz")
    assert resumed.boundaries == edmd.Boundaries(**kw["boundaries"])
    resumed.run(collisions=5000)
    assert whole.counters.rebases >= 8
    assert np.array_equal(whole.state.positions, resumed.state.positions)
    assert np.array_equal(whole.state.velocities, resumed.state.velocities)
    assert np.array_equal(whole.wall_work, resumed.wall_work)


def test_version_8_checkpoints_still_load(tmp_path):
    """Format 8 stored two wall parameters; loading pads them, and the run goes on exactly."""
    from conftest import drop_kept_momentum, rewrite_checkpoint

    st = edmd.State.random(100, 2, packing_fraction=0.2, seed=5, walls="y")
    spec = {"y": (edmd.SawtoothWall(1.0, 0.9), edmd.Wall())}
    whole = edmd.Simulation(st, 0.9, boundaries=spec).run(collisions=3000)
    part = edmd.Simulation(st, 0.9, boundaries=spec).run(collisions=1000)
    part.save(tmp_path / "c.npz")

    def as_v8(meta, data):
        assert meta["version"] == 12 and data["wall_params"].shape == (4, 4)
        meta["version"] = 8
        data["wall_params"] = data["wall_params"][:, :2]
        del data["shear"]  # format 10's; a version-8 file has no shear
        drop_kept_momentum(meta, data)  # nor format 11's kept momentum

    rewrite_checkpoint(tmp_path / "c.npz", tmp_path / "v8.npz", as_v8)
    resumed = edmd.Simulation.load(tmp_path / "v8.npz").run(collisions=2000)
    assert np.array_equal(whole.state.positions, resumed.state.positions)


def test_python_and_oracle_rules():
    w = edmd.SinusoidalWall(0.5, 2.0, 0.8, 0.3)
    t = 1.7
    u = 0.5 * 2.0 * math.sin(2.0 * t + 0.3)
    assert w.velocity(t) == pytest.approx(u)
    assert w.reflect(-1.0, time=t) == pytest.approx(u - 0.8 * (-1.0 - u))
    assert w.offset(t) == pytest.approx(0.5 * (1 - math.cos(2.0 * t + 0.3)))
    assert edmd.SinusoidalWall(0.5, 2.0).offset(0.0) == 0.0  # phase 0: at the face
    assert w.reach == 1.0 and w.peak_speed == 1.0 and not w.conservative
    b = edmd.Boundaries(y=(w, edmd.Wall()))
    assert edmd.Boundaries.from_dict(json.loads(json.dumps(b.to_dict()))) == b
    assert b.moving and not edmd.Boundaries(y=edmd.Wall()).moving
    kind, params = b.lower(2)
    assert kind.tolist() == [0, 0, 4, 1]
    assert params[2].tolist() == [0.8, 0.5, 2.0, 0.3] and params[3].tolist() == [1, 0, 0, 0]


def test_errors_say_what_is_wrong():
    with pytest.raises(InvalidParameterError, match="amplitude"):
        edmd.SinusoidalWall(-0.1, 1.0)
    with pytest.raises(InvalidParameterError, match="angular_frequency"):
        edmd.SinusoidalWall(0.1, -1.0)
    with pytest.raises(InvalidParameterError, match="angular_frequency"):
        edmd.SinusoidalWall(0.1, 0.0)
    with pytest.raises(InvalidParameterError, match=r"\[0, 1\]"):
        edmd.SinusoidalWall(0.1, 1.0, restitution=1.2)
    with pytest.raises(InvalidParameterError, match="phase"):
        edmd.SinusoidalWall(0.1, 1.0, phase=float("inf"))
    st = edmd.State.random(50, 2, box=[10.0, 10.0], seed=1, walls="y")
    with pytest.raises(InvalidParameterError, match="does not fit in the box length 10"):
        edmd.Simulation(
            st, boundaries={"y": (edmd.SinusoidalWall(3.0, 1.0), edmd.SinusoidalWall(2.0, 1.0))}
        )
    # phase π: the wall starts 2A inside its face, where random placements may sit
    with pytest.raises(InvalidStateError, match="moving wall is at time 0"):
        edmd.Simulation(
            edmd.State.random(300, 2, packing_fraction=0.4, seed=1, walls="y"),
            boundaries={"y": edmd.SinusoidalWall(0.4, 1.0, phase=math.pi)},
        )
    with pytest.raises(InvalidParameterError, match="unknown wall kind"):
        boundary.wall_from_dict({"kind": "sinusodal", "amplitude": 1.0})


def _bed(amplitude, seed, collisions):
    """A vibrated bed: 240 disks (ε = 0.9) under g = 1 on an elastic floor vibrating at ω = 10,
    in a box 24 wide and 80 tall. Returns the time series of the kinetic energy per particle
    and the energy books (wall work, dissipated, change of kinetic plus potential energy) over
    the second half of the run."""
    st = edmd.State.random(240, 2, box=[24.0, 80.0], seed=seed, walls="y", temperature=1.0)
    # start as a layer near the floor (the lower third), not spread through the box
    pos = st.positions.copy()
    pos[:, 1] = 0.5 + (pos[:, 1] - 0.5) / 3.0
    st = edmd.State(pos, st.velocities, st.box, check_overlaps=False)
    floor = edmd.SinusoidalWall(amplitude, 10.0, 1.0)
    sim = edmd.Simulation(
        st, 0.9, boundaries={"y": (floor, edmd.Wall())}, gravity=(0.0, -1.0), seed=seed
    )
    sim.run(collisions=collisions // 2)
    w0, d0 = sim.wall_work.sum(), sim.dissipated_energy
    e0 = sim.state.kinetic_energy + sim.potential_energy
    kinetic = []
    for _ in range(20):
        sim.run(collisions=collisions // 40)
        kinetic.append(sim.state.kinetic_energy / sim.n)
    e1 = sim.state.kinetic_energy + sim.potential_energy
    return np.array(kinetic), sim.wall_work.sum() - w0, sim.dissipated_energy - d0, e1 - e0


def test_vibrated_bed_heats_with_the_wall_speed():
    """A bed of inelastic disks on a vibrating floor reaches a steady state: in it, what the
    floor puts in is what the collisions dissipate (within the energy's own fluctuation), and
    the kinetic energy per particle rises with the floor's peak speed A ω (doubling A ω at
    the same ω multiplies it by 2.5, between linear and quadratic; for a dilute vibro-fluidised
    bed it goes as (A ω)^α with α ≈ 1.3–2, e.g. Kumaran, J. Fluid Mech. 364, 163 (1998);
    McNamara & Luding 1998)."""
    slow, w_slow, d_slow, de_slow = _bed(0.1, 1, 200_000)
    fast, w_fast, d_fast, de_fast = _bed(0.2, 1, 200_000)
    for w, d, de in ((w_slow, d_slow, de_slow), (w_fast, d_fast, de_fast)):
        assert w > 0 and d > 0
        assert de == pytest.approx(w - d, rel=1e-9, abs=1e-6)  # the books close
        assert abs(w - d) < 0.1 * d  # steady: in ≈ out
    # measured: 0.38 and 0.95 (ratio 2.5; each mean ±5 %); between linear and quadratic
    ratio = fast.mean() / slow.mean()
    assert 1.8 < ratio < 4.5, (fast.mean(), slow.mean())


# ---------------------------------------------------------------- configs and run directories

_SINE = 'kind = "sinusoidal", amplitude = 0.2, angular_frequency = 8.0'


@pytest.mark.parametrize(
    "table,message",
    [
        ('y = { kind = "sinusoidal", amplitude = 0.2 }', "boundary.y.angular_frequency: required"),
        ('y = { kind = "sinusoidal", amplitude = 0.2, angular_frequency = -1.0 }', "> 0"),
        ('y = { kind = "sinusoidal", amplitude = -0.2, angular_frequency = 1.0 }', ">= 0"),
        ('y = { kind = "sinusoidl", amplitude = 0.2 }', 'did you mean "sinusoidal"'),
        (f"y = {{ {_SINE}, frequency = 1.0 }}", "unknown key"),
    ],
)
def test_config_errors_name_the_key(table, message):
    with pytest.raises(_config.ConfigError, match=message):
        _config.parse_config(f"[system]\nn = 100\n[boundary]\n{table}\n")


def test_config_amplitude_too_large_for_the_box():
    with pytest.raises(_config.ConfigError, match="smaller amplitude or a longer box"):
        _config.parse_config(
            "[system]\nn = 10\nbox = [20.0, 3.0]\n[boundary]\n"
            'y = { kind = "sinusoidal", amplitude = 0.8, '
            "angular_frequency = 1.0 }\n"
        )


def test_config_lowers_to_boundaries():
    cfg = _config.parse_config(
        f"[system]\nn = 100\n[boundary]\n"
        f"y = {{ lower = {{ {_SINE}, restitution = 0.9, phase = 1.0 }}, "
        'upper = "wall" }\ngravity = [0.0, -1.0]\n'
    )
    assert cfg.boundary.boundaries() == edmd.Boundaries(
        y=(edmd.SinusoidalWall(0.2, 8.0, 0.9, 1.0), edmd.Wall())
    )


def test_vibrated_bed_run_directory_resumes_exactly(tmp_path):
    """A vibrated bed from a config (sinusoidal floor, gravity): a resume writes the table an
    uninterrupted run writes."""
    from conftest import assert_resume_matches

    cfg = {
        "system": {"n": 200, "packing_fraction": 0.1, "seed": 2},
        "model": {"restitution": 0.9},
        "boundary": {
            "y": {
                "lower": {"kind": "sinusoidal", "amplitude": 0.3, "angular_frequency": 6.0},
                "upper": "wall",
            },
            "gravity": [0.0, -1.0],
        },
        "record": {"thermo_every": 1.0, "snapshot_every": 5.0},
    }
    table = assert_resume_matches(cfg, tmp_path, 10, 4)
    assert "wall_work" in table.splitlines()[0]


# ---------------------------------------------------------------- GSD metadata
def test_gsd_frames_say_where_the_walls_are(tmp_path):
    """A trajectory written with the run's boundaries and gravity records them in every frame
    (JSON in ``log/edmd/walls``) and the wall planes at the frame's time in GSD coordinates
    (``log/wall_positions``); :func:`read_walls` reads them back; the frame still reads as a
    plain State, and a periodic run's file has no wall entries."""
    from edmd.io import trajectory as tr

    spec = edmd.Boundaries(y=(edmd.SinusoidalWall(0.3, 4.0, 0.9), edmd.Wall()))
    st = edmd.State.random(100, 2, packing_fraction=0.1, seed=2, walls="y")
    sim = edmd.Simulation(st, 0.9, boundaries=spec, gravity=(0.0, -1.0))
    path = tmp_path / "t.gsd"
    times = []
    with tr.TrajectoryWriter(path, boundaries=sim.boundaries, gravity=sim.gravity) as w:
        for _ in range(3):
            sim.run(time=0.37)
            w.append(sim.state, sim.collisions, sim.time)
            times.append(sim.time)
    for i, t in enumerate(times):
        walls = tr.read_walls(path, i)
        assert walls["boundaries"] == spec
        assert walls["gravity"].tolist() == [0.0, -1.0]
        half = st.box[1] / 2
        expected = [np.nan, np.nan, -half + spec.wall(1, False).offset(t), half]
        assert np.allclose(walls["positions"], expected, equal_nan=True, rtol=0, atol=1e-12)
        s = tr.read_frame(path, i)
        r = s.positions[:, 1] - half  # back to the file's coordinates
        assert np.all(r - 0.5 * s.diameters >= walls["positions"][2] - 1e-5)
    assert "time" in tr.read_log(path)
    plain = tmp_path / "p.gsd"
    with tr.TrajectoryWriter(plain, boundaries=edmd.Boundaries()) as w:
        w.append(edmd.State.random(10, 2, packing_fraction=0.1, seed=1), 0, 0.0)
    assert tr.read_walls(plain) is None


def test_a_checkpoint_with_a_particle_behind_the_moving_wall_is_refused(tmp_path):
    """The checkpoint check knows where a moving wall is now: a particle moved behind it (but
    still inside the box's face) is reported; the untouched file loads."""
    from edmd.engine.layout import T, V, X

    wall = edmd.SinusoidalWall(0.4, 2.0, 1.0)
    st = edmd.State.random(100, 2, packing_fraction=0.1, seed=3, walls="y")
    sim = edmd.Simulation(st, boundaries={"y": (wall, edmd.Wall())})
    sim.run(time=math.pi / 2.0)  # half a period: the wall is 2A = 0.8 inside its face
    sim.save(tmp_path / "c.npz")
    edmd.Simulation.load(tmp_path / "c.npz")
    with np.load(tmp_path / "c.npz") as z:
        data = {k: z[k] for k in z.files}
    P, now = data["P"], data["fs"][engine_state.T_NOW]
    i = int(np.argmin(P[:, X + 1] + P[:, V + 1] * (now - P[:, T])))
    P[i, X + 1], P[i, V + 1], P[i, T] = 0.5 + 0.2, 0.0, now  # 0.2 inside the face
    np.savez(tmp_path / "behind.npz", **data)
    with pytest.raises(edmd.CheckpointError, match="behind the moving wall"):
        edmd.Simulation.load(tmp_path / "behind.npz")
