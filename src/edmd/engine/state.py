"""The engine state as a few named groups of flat arrays, and the one table that describes them.

Every array the engine keeps is a row of :data:`FIELDS`: its name, its group, its dtype, its
shape in terms of the system's sizes, the value it starts with and whether it must start on a
cache line. That one table drives allocation (:func:`allocate`), checkpoint save and load (the
arrays are stored under their names) and the checkpoint's shape and dtype check
(:func:`check_arrays`); a new array is one new row.

The kernels receive the groups as NamedTuples of arrays (:func:`groups`): ``Particles``,
``Grid`` (with its ``Walls``), ``Neighbours`` (empty in the cell scheme), ``Events``,
``Calendar``, ``Scalars`` and ``Model`` (with its ``Drive``), plus the run's ``Limits``. A
NamedTuple is unpacked into its members by the compiler, so a kernel that takes a group costs
what the same kernel with the arrays spelled out does (measured: ``benchmarks/RESULTS.md``).

The scalars of a run live in two small arrays, so that the loop can stop and resume exactly;
their entries have names (:data:`REALS`, :data:`COUNTS`), and the index constants below are
derived from those names, in the order the checkpoint stores them:

``fs`` (float64): t_now engine time, base true time at engine time 0, scale S (engine velocities
are S × true ones), true_now true time, virial Σ σ_ij |Δp| (true units), dissipated energy lost
(true units), energy kinetic energy in engine units, mass total mass, dmin smallest diameter.

``ist`` (int64): collisions, events, crossings, stale events, bad_i / bad_j (the pair that
stopped a collapsing run), rescales, rebases, idle (events since the last collision), rebuilds
(of neighbour lists).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .collide import N_PARAMS, N_ROUGH
from .jit import kernel
from .layout import INDEX, WIDTH, aligned_copy, aligned_zeros
from .queue import QOFF, buckets_for
from .transport import LENGTH as FLUX_LENGTH
from .wall_kinds import KIND_SINUSOIDAL, N_WALL_PARAMS

REALS = (
    "t_now",
    "base",
    "scale",
    "true_now",
    "virial",
    "dissipated",
    "energy",
    "mass",
    "dmin",
    # the total momentum the run keeps (engine units, zero-padded in 2D): where only
    # collisions change velocities it is conserved, and its round-off is removed at re-basings
    "momentum_x",
    "momentum_y",
    "momentum_z",
)
COUNTS = (
    "collisions",
    "events",
    "crossings",
    "stale",
    "bad_i",
    "bad_j",
    "rescales",
    "rebases",
    "idle",
    "rebuilds",
)

# Index constants for the kernels (compiled code reads module-level integers as constants).
T_NOW, BASE, SCALE, TRUE_NOW, VIRIAL, DISSIPATED, ENERGY, MASS, DMIN, MOMENTUM = range(
    len(REALS) - 2
)
(COLLISIONS, EVENTS, CROSSINGS, STALE, BAD_I, BAD_J, RESCALES, REBASES, IDLE, REBUILDS) = range(
    len(COUNTS)
)


#: the partner of an unknown candidate collision (``Events.cand``): the next prediction scans
#: every neighbour cell
UNKNOWN = -2.0

#: parameters per wall (``engine/wall_kinds.py``)
WALL_PARAMS = N_WALL_PARAMS


class Particles(NamedTuple):
    """Per-particle arrays, in engine order (engine particle k is the user's ``order[k]``)."""

    P: np.ndarray  # (N, WIDTH) float64 records: position at the particle's clock,
    # velocity, clock, diameter
    mass: np.ndarray  # (N,) float64
    ncoll: np.ndarray  # (N,) int64 collisions of each particle: an event's validity stamp
    tlast: np.ndarray  # (N,) float64 true time of the last collision (-inf: none)
    burst: np.ndarray  # (N,) collisions in a row within the collapse time scale
    images: np.ndarray  # (N, d) int64 periodic images crossed
    order: np.ndarray  # (N,) int64 the user's index of each engine particle
    spin: np.ndarray  # (N, 3) float64 angular velocities in engine units (S × true ones;
    # ω_z in column 2 in 2D); no rows for smooth particles


class Grid(NamedTuple):
    """The periodic box and its cell lists (:mod:`edmd.engine.cells`)."""

    box: np.ndarray  # (d,) float64 box lengths
    ncell: np.ndarray  # (d,) int64 cells per axis
    cellw: np.ndarray  # (d,) float64 cell widths
    cellc: np.ndarray  # (N, d) cell coordinates of each particle
    head: np.ndarray  # (cells,) first particle of each cell (-1: empty)
    nxt: np.ndarray  # (N,) next particle in the cell (-1: last)
    prv: np.ndarray  # (N,) previous particle in the cell (-1: first)
    gravity: np.ndarray  # (d,) float64 the uniform field g (zeros: none; edmd.engine.gravity)
    shear: np.ndarray  # (3,) float64 Lees–Edwards shear rate γ̇, the boundary's work and the
    # collisional momentum transfer Σ r_x Δp_y (edmd.engine.shear)
    skin: float  # crossing skin (derived from cellw and the diameters, not stored)
    period: np.ndarray  # (d,) the image shift across each axis: box[k], NaN on walled axes
    # (derived, not stored): a pair "across" a wall then never meets
    g_norm: float  # |g| (derived): 0 without gravity, the kernels' test for it
    walls: Walls  # the box's walls (no rows: a periodic box)
    jump: float  # (derived) γ̇ L_y, true units: 0 without shear, the kernels' test


class Walls(NamedTuple):
    """The hard walls of the box (:mod:`edmd.engine.walls`): per wall w = 2k (lower) and
    2k + 1 (upper) of axis k; in a fully periodic box the arrays have no rows."""

    kind: np.ndarray  # (2d,) int64 wall kind (0 on periodic axes)
    params: np.ndarray  # (2d, WALL_PARAMS) float64 the wall's parameters, zero-padded
    # (edmd.boundary: ε_w; T_w; ε_w, V; ε_w, A, ω, φ)
    impulse: np.ndarray  # (2d,) float64 normal momentum taken up (true units)
    work: np.ndarray  # (2d,) float64 kinetic energy put in (true units; < 0: taken out)
    hits: np.ndarray  # (2d,) int64 particles that hit the wall
    clock: np.ndarray  # the Scalars' fs (the same array, not stored twice): a moving wall's
    # phase follows the true time base + S t
    moving: bool  # (derived) some wall is sinusoidal: the kernels' test for it


class Neighbours(NamedTuple):
    """Neighbour lists with a shell (:mod:`edmd.engine.neighbours`); in the cell scheme the
    arrays have no rows (:func:`listed` is False)."""

    centre: np.ndarray  # (N, 3) float64 each particle's position when its list was built
    nbr: np.ndarray  # (N, capacity) the list members
    # (N,) list lengths; the name shadows tuple.count, which the kernels never call
    count: np.ndarray  # type: ignore[assignment]
    delta: float  # how far a particle may move from its centre before it rebuilds


class Events(NamedTuple):
    """Each particle's predicted event (the time lives in the calendar)."""

    partner: np.ndarray  # (N,) j >= 0 a collision with j, -1 - w a crossing of cell wall w
    stamp: np.ndarray  # (N,) int64 the partner's ncoll when predicted (stale if changed)
    kick_at: np.ndarray  # (N,) float64 engine time of each particle's next random kick
    # (edmd.engine.drive); no rows when the gas is not driven
    cand: np.ndarray  # (N, 2) float64 the earliest collision a particle whose event is not a
    # collision found when it was predicted: its engine time and partner (−1: none; −2:
    # unknown), the partner's stamp in ``stamp`` (edmd.engine.predict, the crossing's layer)


class Calendar(NamedTuple):
    """The event calendar (:mod:`edmd.engine.queue`)."""

    queue: np.ndarray  # (N + QOFF, 2) float64 header rows, then the heap's (time, particle) rows
    hpos: np.ndarray  # (N, 3) heap slot or bucket of each particle, bucket-list links
    qkey: np.ndarray  # (N,) float64 event time of a particle in a bucket
    qhead: np.ndarray  # (buckets,) first particle of each bucket


class Scalars(NamedTuple):
    """The run's named scalars (see the module docstring for the entries)."""

    fs: np.ndarray  # (len(REALS),) float64
    ist: np.ndarray  # (len(COUNTS),) int64
    flux: np.ndarray  # (transport.LENGTH,) float64 the Einstein–Helfand integrals
    # (edmd.engine.transport); no rows when transport is not tracked


class Drive(NamedTuple):
    """Random driving (:mod:`edmd.engine.drive`) and the random stream every stochastic rule
    (kicks, thermal walls) draws from."""

    params: np.ndarray  # (3,) float64 kind (1 white noise, 2 Andersen) and its two
    # parameters (edmd.engine.drive; zeros: none)
    work: np.ndarray  # (1,) float64 kinetic energy the kicks put in (true units)
    kicks: np.ndarray  # (1,) int64 kicks so far
    engine_of: np.ndarray  # (N,) the storage slot of each user particle (no rows: not driven)
    rng: np.ndarray  # (1,) uint64 SplitMix64 state (edmd.engine.walls.uniform)


class Model(NamedTuple):
    """The lowered physics: a restitution model (:meth:`edmd.restitution.RestitutionModel.lower`),
    a roughness model (:meth:`edmd.roughness.RoughnessModel.lower`) and the driving."""

    kind: int
    params: np.ndarray  # (N_PARAMS,) float64
    roughness: np.ndarray  # (N_ROUGH,) float64 kind (0 smooth, edmd.engine.collide), β, q
    drive: Drive


class Limits(NamedTuple):
    """Where one compiled call stops, and the run's settings that act inside the loop."""

    stop_collisions: int  # absolute collision count
    stop_time: float  # absolute true time
    rebase_every: int  # collisions between re-basings of the time origin (0: never)
    rescale_every: int  # collisions between velocity rescalings (0: never)
    rescale_temperature: float
    collapse_collisions: int  # burst length that stops a run as collapsed (0: never)
    collapse_rel_dt: float  # burst time scale in units of dmin / v_rms
    idle_limit: int  # events without a collision that stop a run (0: no limit)
    resort_every: int  # collisions between re-sorts of the storage order (0: never)


@dataclass(frozen=True)
class Field:
    """One engine array: ``shape`` is a tuple of integers and the size names of :func:`sizes`."""

    name: str
    group: type
    dtype: type
    shape: tuple
    fill: float = 0
    aligned: bool = False  # must start on a cache line (:func:`~edmd.engine.layout.aligned_zeros`)


#: every array of the engine state, in the order of the group members above (Events and
#: Scalars store their arrays under their historical checkpoint names)
FIELDS = (
    Field("P", Particles, np.float64, ("n", WIDTH), aligned=True),
    Field("mass", Particles, np.float64, ("n",)),
    Field("ncoll", Particles, np.int64, ("n",)),
    Field("tlast", Particles, np.float64, ("n",), fill=-np.inf),
    Field("burst", Particles, INDEX, ("n",)),
    Field("images", Particles, np.int64, ("n", "dim")),
    Field("order", Particles, np.int64, ("n",)),
    Field("spin", Particles, np.float64, ("spun", 3)),
    Field("box", Grid, np.float64, ("dim",)),
    Field("ncell", Grid, np.int64, ("dim",)),
    Field("cellw", Grid, np.float64, ("dim",)),
    Field("cellc", Grid, INDEX, ("n", "dim")),
    Field("head", Grid, INDEX, ("cells",), fill=-1),
    Field("nxt", Grid, INDEX, ("n",), fill=-1),
    Field("prv", Grid, INDEX, ("n",), fill=-1),
    Field("gravity", Grid, np.float64, ("dim",)),
    Field("shear", Grid, np.float64, (3,)),
    Field("wall_kind", Walls, np.int64, ("walls",)),
    Field("wall_params", Walls, np.float64, ("walls", WALL_PARAMS)),
    Field("wall_impulse", Walls, np.float64, ("walls",)),
    Field("wall_work", Walls, np.float64, ("walls",)),
    Field("wall_hits", Walls, np.int64, ("walls",)),
    Field("centre", Neighbours, np.float64, ("listed", 3)),
    Field("nbr", Neighbours, INDEX, ("listed", "capacity")),
    Field("count", Neighbours, INDEX, ("listed",)),
    Field("evp", Events, INDEX, ("n",)),
    Field("evc", Events, np.int64, ("n",)),
    Field("kick_at", Events, np.float64, ("driven",), fill=np.inf),
    Field("cand", Events, np.float64, ("n", 2), fill=UNKNOWN, aligned=True),
    Field("queue", Calendar, np.float64, ("slots", 2), aligned=True),
    Field("hpos", Calendar, INDEX, ("n", 3)),
    Field("qkey", Calendar, np.float64, ("n",)),
    Field("qhead", Calendar, INDEX, ("buckets",), fill=-1),
    Field("fs", Scalars, np.float64, (len(REALS),)),
    Field("ist", Scalars, np.int64, (len(COUNTS),)),
    Field("flux", Scalars, np.float64, ("transport",)),
    Field("params", Model, np.float64, (N_PARAMS,)),
    Field("roughness", Model, np.float64, (N_ROUGH,)),
    Field("kick_params", Drive, np.float64, (3,)),
    Field("kick_work", Drive, np.float64, (1,)),
    Field("kicks", Drive, np.int64, (1,)),
    Field("engine_of", Drive, INDEX, ("driven",)),
    Field("rng", Drive, np.uint64, (1,)),
)

NAMES = tuple(f.name for f in FIELDS)


def sizes(
    n: int,
    dim: int,
    cells: int,
    capacity: int = 0,
    walled: bool = False,
    driven: bool = False,
    rough: bool = False,
    transport: bool = False,
) -> dict:
    """The size names the table's shapes use (``capacity`` 0: the cell scheme, no lists;
    ``walled`` False: a periodic box, no wall rows; ``driven`` False: no kick rows;
    ``rough`` False: smooth particles, no spin rows; ``transport`` False: no Helfand
    integrals)."""
    return {
        "n": n,
        "dim": dim,
        "cells": cells,
        "slots": n + QOFF,
        "buckets": buckets_for(n),
        "listed": n if capacity > 0 else 0,
        "capacity": capacity,
        "walls": 2 * dim if walled else 0,
        "driven": n if driven else 0,
        "spun": n if rough else 0,
        "transport": FLUX_LENGTH if transport else 0,
    }


def shape_of(field: Field, size: dict) -> tuple:
    return tuple(size[s] if isinstance(s, str) else s for s in field.shape)


def allocate(
    n: int,
    dim: int,
    cells: int,
    group: type | None = None,
    capacity: int = 0,
    walled: bool = False,
    driven: bool = False,
    rough: bool = False,
    transport: bool = False,
) -> dict:
    """Every engine array (or those of one group), at its start value, by name."""
    size = sizes(n, dim, cells, capacity, walled, driven, rough, transport)
    out = {}
    for f in FIELDS:
        if group is not None and f.group is not group:
            continue
        shape = shape_of(f, size)
        if f.aligned:
            a = aligned_zeros(*shape)
            a[:] = f.fill
        else:
            a = np.full(shape, f.fill, f.dtype)
        out[f.name] = a
    return out


def new_calendar(n: int) -> Calendar:
    """An empty calendar for n particles, to be filled by :func:`~edmd.engine.queue.heap_build`."""
    return Calendar(*allocate(n, 0, 0, Calendar).values())


def adopt(arrays: dict) -> dict:
    """Engine arrays read from a file, made contiguous and, where the table asks, line-aligned."""
    out = {}
    for f in FIELDS:
        a = np.ascontiguousarray(arrays[f.name])
        out[f.name] = aligned_copy(a) if f.aligned else a
    return out


def check_arrays(arrays: dict, n: int, dim: int) -> str | None:
    """None if ``arrays`` holds every field at its shape and dtype, else what is wrong. The
    sizes the file does not state are read off the arrays that define them: the cells from
    ``ncell``, the lists' capacity from ``nbr`` (0, no rows: the cell scheme), whether the box
    has walls from ``wall_kind`` (no rows: periodic), whether it is driven from ``kick_at``,
    whether its particles are rough from ``spin``, whether it tracks transport from ``flux``."""
    missing = [f.name for f in FIELDS if f.name not in arrays]
    if missing:
        return f"lacks arrays {missing}: not a complete checkpoint"
    ncell = arrays["ncell"]
    cells = int(np.prod(ncell)) if ncell.shape == (dim,) else -1
    nbr = arrays["nbr"]
    capacity = nbr.shape[1] if nbr.ndim == 2 and nbr.shape[0] > 0 else 0
    walled = arrays["wall_kind"].ndim == 1 and arrays["wall_kind"].shape[0] > 0
    driven = arrays["kick_at"].ndim == 1 and arrays["kick_at"].shape[0] > 0
    rough = arrays["spin"].ndim == 2 and arrays["spin"].shape[0] > 0
    transport = arrays["flux"].ndim == 1 and arrays["flux"].shape[0] > 0
    size = sizes(n, dim, cells, capacity, walled, driven, rough, transport)
    for f in FIELDS:
        shape, a = shape_of(f, size), arrays[f.name]
        if a.shape != shape or a.dtype != f.dtype:
            return (
                f"array {f.name!r} has shape {a.shape} and dtype {a.dtype}, expected "
                f"{shape} {np.dtype(f.dtype)}"
            )
    return None


def period_of(box: np.ndarray, wall_kind: np.ndarray) -> np.ndarray:
    """The image shift per axis (:attr:`Grid.period`): the box length, NaN on walled axes."""
    period = np.array(box, np.float64)
    if wall_kind.shape[0]:
        period[wall_kind[0::2] != 0] = np.nan
    return period


def groups(arrays: dict, skin: float, kind: int, delta: float):
    """The named groups (Particles, Grid, Neighbours, Events, Calendar, Scalars, Model) over
    ``arrays``; the Walls are a member of the Grid."""

    def members(group):
        return [arrays[f.name] for f in FIELDS if f.group is group]

    # the table's rows come first in each group, then the derived members (mypy cannot count
    # the rows of a list unpacked into a NamedTuple: hence the ignores)
    nb = Neighbours(*members(Neighbours), delta)  # type: ignore[call-arg]
    walls = Walls(
        *members(Walls),
        arrays["fs"],  # type: ignore[call-arg]
        bool(np.any(arrays["wall_kind"] == KIND_SINUSOIDAL)),
    )
    grid = Grid(
        *members(Grid),
        skin,  # type: ignore[call-arg]
        period_of(arrays["box"], arrays["wall_kind"]),
        float(np.sqrt(np.sum(arrays["gravity"] ** 2))),
        walls,
        float(arrays["shear"][0] * arrays["box"][1]),
    )
    return (
        Particles(*members(Particles)),
        grid,
        nb,
        Events(*members(Events)),
        Calendar(*members(Calendar)),
        Scalars(*members(Scalars)),
        Model(kind, *members(Model), Drive(*members(Drive))),  # type: ignore[call-arg]
    )


@kernel(inline="always")
def set_event(i, partner, particles, events):
    """Store particle i's predicted event: its code and, for a collision, the partner's
    collision count as the stamp that tells later whether the event went stale."""
    events.partner[i] = partner
    if partner >= 0:
        events.stamp[i] = particles.ncoll[partner]
    else:
        events.stamp[i] = -1


@kernel(inline="always")
def set_event_candidate(i, t, partner, tc, candidate, particles, events):
    """:func:`set_event`, keeping, when the event is not a collision, the earliest collision
    found (partner ``candidate`` at engine time t + tc; −1: none) in ``events.cand`` with its
    partner's stamp, so that the prediction after a cell crossing can start from it."""
    set_event(i, partner, particles, events)
    if partner >= 0:
        return
    events.cand[i, 0] = t + tc
    events.cand[i, 1] = candidate
    events.stamp[i] = particles.ncoll[candidate] if candidate >= 0 else -1
