"""Simulation: a thin Python driver around the compiled event loop.

The Simulation owns the engine arrays (positions at particle-local clocks, velocities, cells,
the event queue) and calls :func:`edmd.engine.loop.run_loop` in chunks. Between chunks Python
checks for Ctrl-C and feeds observers; a stop never writes into the engine state, so a run cut
into any chunks is bit-identical to one uninterrupted run.

Conventions: k_B = 1, times in simulation units (σ √(m/T) for σ = m = T = 1), ``collisions``
counts pair collisions C, collisions per particle c = 2C/N.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import boundary as _boundary
from . import driving as _driving
from . import restitution as _restitution
from . import roughness as _roughness
from ._version import __version__
from .engine import drive as _drive
from .engine import layout as _L
from .engine import loop as _loop
from .engine import state as _E
from .engine import transport as _transport
from .engine.cells import cell_skin, cell_width, grid_shape
from .engine.queue import ID, KEY, QOFF, heap_build
from .engine.storage import resort, spatial_order
from .engine.validate import check_state, require_memory, simulation_bytes
from .errors import (
    CheckpointError,
    InelasticCollapseError,
    InvalidParameterError,
    InvalidStateError,
    SimulationError,
)
from .io.files import atomic_file
from .state import State

CHECKPOINT_FORMAT = "edmd-checkpoint"
#: version 12: each particle's candidate collision (``cand``, the prediction after a crossing
#: starts from it); version 11: the total momentum the run keeps (the last three reals);
#: version 10: the Lees–Edwards shear (``shear``: rate, work, collisional transfer); version 9:
#: the wall parameters have 4 columns (the sinusoidal wall's ε_w, A, ω, φ); the
#: spins and the lowered roughness model; the Einstein–Helfand integrals (``flux``); version
#: 8 added the gravity, version 7 the driving (``Drive``, the kick clocks), version 6 the walls
#: and the random stream
CHECKPOINT_VERSION = 12
_INDEX = _L.INDEX
_INDEX_ARRAYS = ("burst", "cellc", "head", "nxt", "prv", "evp", "hpos")
#: older versions that load exactly (version 2 kept the queue's keys and particles apart;
#: versions 2 and 3 kept all events in one heap, which loading turns into the calendar;
#: version 4 had no names for the scalars, which were those of version 5; version 5 had no
#: walls, version 6 no driving, version 7 no gravity, version 8 two wall parameters, no
#: roughness and no transport integrals, version 9 no shear, version 10 no kept momentum,
#: version 11 no candidate collisions)
CHECKPOINT_READS = (2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
#: collisions per compiled call: small enough that Ctrl-C is answered within a fraction of a second
CHUNK = 1 << 20

_NO_LIMIT = np.iinfo(np.int64).max


@dataclass
class Counters:
    """Event statistics since the start: collisions, all events, cell crossings, stale events."""

    collisions: int
    events: int
    crossings: int
    stale: int
    rescales: int
    rebases: int


def _from_v2(data) -> None:
    """Turn a version-2 checkpoint into version 3 exactly: the separate heap arrays become the
    queue slot for slot, 64-bit indices become 32-bit ones. (The continuation agrees with the
    engine that wrote the file to round-off, not bit for bit: pair arithmetic across periodic
    images rounds differently since.)"""
    for k in _INDEX_ARRAYS:
        if k in data and data[k].dtype == np.int64:
            data[k] = data[k].astype(_INDEX)
    if "heap" not in data or "hkey" not in data:
        return  # the completeness check reports it
    heap, hkey = data.pop("heap"), data.pop("hkey")
    if heap.ndim != 1 or heap.shape != hkey.shape:
        return  # the shape check reports the incomplete checkpoint
    q = np.zeros((heap.shape[0] + QOFF, 2))
    q[QOFF:, 0] = hkey
    q[QOFF:, 1] = heap
    data["queue"] = q


def _from_v3(data) -> None:
    """Turn a version-3 checkpoint (one heap over all particles) into version 4 (the calendar):
    every particle keeps its event time, and the calendar is built over them. The events come
    out in the same order, so the continuation is the one the old file would have given (bit
    for bit, unless two events had exactly the same time)."""
    queue, hpos = data.get("queue"), data.get("hpos")
    if queue is None or hpos is None or queue.ndim != 2 or hpos.ndim != 1:
        return  # the completeness and shape checks report it
    n = hpos.shape[0]
    if queue.shape != (n + QOFF, 2):
        return
    ids = queue[QOFF:, ID].astype(np.int64)
    if not np.array_equal(np.sort(ids), np.arange(n)):
        return  # not a permutation: the file is corrupt; the engine would reject its state
    key = np.empty(n)
    key[ids] = queue[QOFF:, KEY]
    calendar = _E.new_calendar(n)
    heap_build(calendar, key)
    data.update(calendar._asdict())


def _from_v4(data) -> None:
    """Turn a version-4 (or converted older) checkpoint into version 5: no neighbour lists
    (the cell scheme) and a rebuild counter of 0."""
    if "centre" not in data:
        data.update(_E.allocate(0, 0, 0, _E.Neighbours))
    ist = data.get("ist")
    if ist is not None and ist.shape == (len(_E.COUNTS) - 1,):
        data["ist"] = np.append(ist, np.int64(0))


def _from_v5(data) -> None:
    """Turn a version-5 (or converted older) checkpoint into version 6: a periodic box (no
    wall rows) and a random stream that was never used."""
    if "wall_kind" not in data:
        data.update(_E.allocate(0, 0, 0, _E.Walls))
        data["rng"] = np.zeros(1, np.uint64)


def _from_v7(data) -> None:
    """Turn a version-7 (or converted older) checkpoint into version 8: no gravity, and the
    driving's parameters led by their kind (version 7 knew white noise only)."""
    if "gravity" not in data and "box" in data:
        data["gravity"] = np.zeros(np.asarray(data["box"]).shape, np.float64)
    params = data.get("kick_params")
    if params is not None and params.shape == (2,):
        data["kick_params"] = np.concatenate([[1.0 if np.any(params) else 0.0], params])


def _from_v8(data) -> None:
    """Turn a version-8 (or converted older) checkpoint into version 9: the wall parameters
    padded with zeros to their 4 columns (the kinds before the sinusoidal wall used two), and
    smooth particles (no spin rows, the smooth roughness kind), no transport integrals."""
    params = data.get("wall_params")
    width = _E.WALL_PARAMS
    if params is not None and params.ndim == 2 and params.shape[1] < width:
        data["wall_params"] = np.pad(params, ((0, 0), (0, width - params.shape[1])))
    if "spin" not in data:
        data["spin"] = np.zeros((0, 3))
    if "roughness" not in data:
        data["roughness"] = _roughness.Smooth().lower(2)
    if "flux" not in data:
        data["flux"] = np.zeros(0, np.float64)


def _from_v9(data) -> None:
    """Turn a version-9 (or converted older) checkpoint into version 10: no shear."""
    if "shear" not in data:
        data["shear"] = np.zeros(3, np.float64)


def _kept_momentum(masses: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """(3,) the total momentum a run keeps (``fs[MOMENTUM]``): that of these velocities (N, d),
    any units, or zero where it is round-off (within 1e-12 of the thermal momentum √(Σ m v²
    · M), as ``State.random`` leaves a gas at rest as a whole)."""
    momentum = np.zeros(3)
    momentum[: velocities.shape[1]] = masses @ velocities
    thermal = math.sqrt(float(masses @ np.sum(velocities * velocities, axis=1)) * masses.sum())
    return momentum if np.linalg.norm(momentum) > 1e-12 * thermal else np.zeros(3)


def _from_v10(data, meta) -> None:
    """Turn a version-10 (or converted older) checkpoint into version 11: the run keeps the
    total momentum it has now (the three last reals), by the rule of a new run."""
    fs = np.asarray(data["fs"], np.float64)
    if fs.shape[0] == len(_E.REALS) - 3:
        velocities = np.asarray(data["P"], np.float64)[:, _L.V : _L.V + int(meta["dim"])]
        momentum = _kept_momentum(np.asarray(data["mass"], np.float64), velocities)
        data["fs"] = np.concatenate([fs, momentum])
        meta["scalars"] = {"fs": list(_E.REALS), "ist": list(_E.COUNTS)}


def _from_v11(data) -> None:
    """Turn a version-11 (or converted older) checkpoint into version 12: every particle's
    candidate collision is unknown, so each one's next prediction scans all its neighbour
    cells, as the older versions always did (the run goes on exactly)."""
    if "cand" not in data:
        n = np.asarray(data["P"]).shape[0]
        data["cand"] = np.full((n, 2), _E.UNKNOWN)


def _shear_rate(rate, dim, boundaries, gravity, driving, scheme) -> float:
    """The validated Lees–Edwards shear rate (0: none)."""
    if isinstance(rate, (bool, np.bool_)):
        raise InvalidParameterError(f"shear_rate must be a number, got {rate!r}")
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"shear_rate must be a number, got {rate!r}") from None
    if not math.isfinite(rate):
        raise InvalidParameterError(f"shear_rate must be finite, got {rate!r}")
    if rate == 0.0:
        return 0.0
    clash = [
        name
        for name, on in (
            ("walls", bool(boundaries.axes(dim))),
            ("gravity", bool(np.any(gravity))),
            ("driving", driving is not None),
            ("scheme='neighbours'", scheme == "neighbours"),
        )
        if on
    ]
    if clash:
        raise InvalidParameterError(
            f"Lees–Edwards shear (shear_rate={rate:g}: flow along x, gradient along y) needs a "
            f"box periodic on every axis in the cell scheme; drop {' and '.join(clash)} or the "
            "shear"
        )
    return rate


class HelfandMoments(NamedTuple):
    """The Einstein–Helfand moments of a run at ``time`` (true units, centre-of-mass frame,
    from the start of the run): ``stress`` (d, d), A_ab = ∫ V P_ab dt (kinetic Σ m c_a c_b
    integrated over time plus Σ over collisions of Δp_a r_b), and ``heat`` (d,),
    B_a = ∫ V J_a dt (kinetic Σ ½ m |c|² c_a integrated plus Σ over collisions of the energy
    carried across the pair, ½ (ΔE₁ − ΔE₂) r_a); c = v − U the peculiar velocities, U the
    centre-of-mass velocity. :mod:`edmd.engine.transport` keeps them exactly;
    :func:`edmd.analysis.transport.transport_coefficients` turns their spread into the shear
    viscosity and the thermal conductivity."""

    time: float
    stress: np.ndarray
    heat: np.ndarray


def _gravity_vector(gravity, dim, boundaries) -> np.ndarray:
    """The field g as d floats, checked: finite, and only along walled axes."""
    if gravity is None:
        return np.zeros(dim)
    try:
        g = np.array(gravity, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"gravity must be {dim} numbers, got {gravity!r}") from None
    if g.shape != (dim,) or not np.all(np.isfinite(g)):
        raise InvalidParameterError(f"gravity must be {dim} finite numbers, got {gravity!r}")
    walled = set(boundaries.axes(dim))
    floorless = [k for k in range(dim) if g[k] != 0 and k not in walled]
    if floorless:
        axes = "".join("xyz"[k] for k in floorless)
        raise InvalidParameterError(
            f"gravity along {axes} needs walls on that axis (a floor to stand on), e.g. "
            f"boundaries={{{axes[0]!r}: edmd.Wall()}} and State.random(..., walls={axes!r})"
        )
    return g


def _from_v6(data) -> None:
    """Turn a version-6 (or converted older) checkpoint into version 7: no driving (the random
    stream stays)."""
    if "kick_at" not in data:
        drive = _E.allocate(0, 0, 0, _E.Drive)
        drive.pop("rng")
        data.update(drive, kick_at=np.zeros(0))


#: schemes of event detection (``Simulation(scheme=...)``)
SCHEMES = ("auto", "cells", "neighbours")
#: default shell of the neighbour scheme, in units of the largest diameter: lists hold the
#: particles whose list centres are closer than σ_ij + shell × σ_max
DEFAULT_SHELL = 0.5


def default_resort_every(n: int) -> int:
    """Collisions between re-sorts of the storage order (0: never): none below N = 10⁵, where
    the arrays fit the caches; every 20 collisions per particle from 10⁵ on (an aged dilute gas
    of 2·10⁵ disks ran 11 % faster re-sorted); every 5 from 10⁶ on. A dilute gas's particles
    cross about three cells per collision, so its order decays within a few collisions per
    particle: at 10⁶ disks re-sorting every 5 ran 5 % faster than every 20 (median of eight
    alternating pairs, η = 0.05 and 0.3; every 2.5 lost again), while at 10⁵ (2D η = 0.3) it
    ran 5 % slower, the re-sort's cost (0.07–0.5 s at 10⁶, the less the less has moved) not
    yet earned back (benchmarks/RESULTS.md)."""
    if n >= 1_000_000:
        return 5 * n // 2
    return 10 * n if n >= 100_000 else 0


def choose_scheme(n: int, dim: int, packing_fraction: float) -> str:
    """The scheme ``scheme="auto"`` takes for a system (from the measurements in
    benchmarks/RESULTS.md)."""
    return "cells"


def _list_capacity(n, box, dmax, delta) -> int:
    """A first capacity of the neighbour lists: twice the mean number of particles whose
    centres lie within dmax + 2δ, plus 8 (a list that overflows later is grown)."""
    box = np.asarray(box, np.float64)
    dim = box.shape[0]
    r = dmax + 2.0 * delta
    volume = math.pi * r * r if dim == 2 else 4.0 / 3.0 * math.pi * r**3
    return int(2.0 * n / float(np.prod(box)) * volume) + 8


def _skin_of(a) -> float:
    """The crossing skin (:func:`~edmd.engine.cells.cell_skin`) of the engine arrays ``a``.
    Derived, not stored, so a loaded run derives the same value its writer did (and a file of an
    engine without the skin continues correctly too: its particles lie inside their cells,
    which the skin allows)."""
    return cell_skin(a["cellw"], a["P"][:, _L.D].max())


def _time_value(x, name) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {x!r}") from None
    if not (x >= 0 and math.isfinite(x)):
        raise InvalidParameterError(f"{name} must be finite and >= 0, got {x!r}")
    return x


def _nonneg_int(x, name):
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 0:
        raise InvalidParameterError(f"{name} must be a non-negative integer, got {x!r}")
    return int(x)


class Simulation:
    """Event-driven dynamics of a :class:`State`.

    Parameters
    ----------
    state : the initial State (copied).
    restitution : a float in [0, 1] (a :class:`~edmd.restitution.Constant`) or a model object.
    rescale_every : if given, every that many collisions the centre-of-mass velocity is removed
        and the engine velocities are rescaled to ``rescale_temperature`` (default: the initial
        temperature). True time and true velocities are tracked through the cumulative factor, so
        ``sim.time`` and ``sim.state`` are unchanged physics; long cooling runs never underflow.
        (The scaled homogeneous cooling state is unchanged by such rescaling.)
    rebase_every : collisions between time re-basings (default ≈ 16 per particle).
    collapse_collisions, collapse_rel_dt : inelastic-collapse detector: a particle with more than
        ``collapse_collisions`` collisions in a row, each less than ``collapse_rel_dt`` × (smallest
        diameter / rms speed) after its previous one, stops the run with
        :class:`~edmd.errors.InelasticCollapseError`. ``collapse_collisions=0`` disables it.
    scheme : how partners are found: ``"cells"`` (cell lists, a crossing event at each cell
        wall), ``"neighbours"`` (neighbour lists with a shell, Smallenburg 2022: a rebuild event
        when a particle has moved half the shell) or ``"auto"`` (:func:`choose_scheme`). Both
        give the same collisions; only the speed differs.
    shell : the neighbour scheme's shell in units of the largest diameter (default 0.5: lists
        hold pairs whose list centres are closer than σ_ij + 0.5 σ_max).
    resort_every : collisions between re-sorts of the particles' storage along the Morton curve
        of their cells (:mod:`edmd.engine.storage`; 0 never; default :func:`default_resort_every`).
        A re-sort renames particles inside the engine only: results are unchanged.
    boundaries : the box's boundaries (:class:`edmd.Boundaries` or a dict such as
        ``{"y": edmd.Wall()}``; default: periodic on every axis). Every particle must lie at
        least its radius inside a wall (``State.random(..., walls="y")`` places them so);
        a :class:`edmd.SinusoidalWall` is taken where it is at time 0, and the box must hold
        both walls' excursions (2A each) plus a particle. Walls need the cell scheme.
    gravity : a uniform field g, d numbers (e.g. ``(0, -1)``; default none). Only along axes
        with walls (a floor to stand on); no ``rescale_every``. ``sim.potential_energy`` is
        −Σ m g·r; kinetic plus potential energy changes only in collisions and wall hits.
    driving : energy input that makes a granular gas reach a steady state: an
        :class:`edmd.WhiteNoise` (random kicks) or :class:`edmd.Andersen` (a heat bath;
        both the cell scheme, no ``rescale_every``), or None.
    roughness : the tangential rule of the collisions: None or :class:`edmd.Smooth` (the
        default: no spins), a :class:`edmd.ConstantRoughness` (β in [−1, 1] and the inertia
        factor q of I = q m (σ/2)²) or a float β (ConstantRoughness(β)). Rough particles spin
        (``state.angular_velocities``, ``sim.angular_velocities``);
        ``sim.translational_temperature`` is Σ m (v − V_cm)²/(d N), ``sim.rotational_temperature``
        Σ I ω²/(f N) with f = 1 (2D) or 3 (3D) rotational degrees of freedom.
    seed : the seed (a non-negative int, default 0) of the engine's random draws (thermal
        walls, kicks): the same state, settings and seed give the same run; give independent
        replicas different seeds. The stream's state is part of every checkpoint: a resumed run
        draws what an uninterrupted one would.
    transport : if True, accumulate the Einstein–Helfand moments (:attr:`helfand`) from which
        :mod:`edmd.analysis.transport` measures the shear viscosity and the thermal
        conductivity (O(1) work per collision; the trajectory is the same). A periodic box
        without driving, gravity or ``rescale_every`` (the moments assume that only collisions
        change velocities).
    shear_rate : γ̇ of uniform shear flow through Lees–Edwards boundaries (default 0: none):
        flow along x, gradient along y; the row of images above the box slides by
        δ = γ̇ L_y t and moves γ̇ L_y faster along x (:mod:`edmd.engine.shear`). Start from
        velocities with the flow in them (``state.sheared(shear_rate)``). A periodic box in the
        cell scheme without gravity, driving, ``rescale_every`` or transport. Temperatures are
        then those of the peculiar velocities (:attr:`peculiar_velocities`, relative to
        u_x = γ̇ (y − L_y/2)); :attr:`shear_work` is the viscous heating and
        :attr:`shear_transfer` the collisional stress (:mod:`edmd.analysis.shear`).
    """

    # set by _configure (the settings) and _attach (the engine arrays and their groups), which
    # a new run and a loaded one share
    model: _restitution.RestitutionModel
    roughness: _roughness.RoughnessModel
    gravity: np.ndarray
    driving: _driving.DrivingModel | None
    boundaries: _boundary.Boundaries
    scheme: str
    shell: float
    transport: bool
    observers: list
    checkpoint_extra: dict
    _a: dict
    _par: _E.Particles
    _grid: _E.Grid
    _nb: _E.Neighbours
    _ev: _E.Events
    _cal: _E.Calendar
    _sc: _E.Scalars
    _model: _E.Model

    def __init__(
        self,
        state: State,
        restitution=1.0,
        *,
        rescale_every: int | None = None,
        rescale_temperature: float | None = None,
        rebase_every: int | None = None,
        collapse_collisions: int = 100,
        collapse_rel_dt: float = 1e-9,
        scheme: str = "auto",
        shell: float | None = None,
        resort_every: int | None = None,
        boundaries=None,
        gravity=None,
        driving=None,
        seed: int = 0,
        roughness=None,
        transport: bool = False,
        shear_rate: float = 0.0,
    ):
        if not isinstance(state, State):
            raise InvalidParameterError(
                f"Simulation needs an edmd.State, got {type(state).__name__}"
            )
        n, dim = state.n, state.dim
        if rescale_temperature is None:
            rescale_temperature = state.temperature
        self._configure(
            _restitution.as_model(restitution),
            n,
            rescale_every,
            rescale_temperature,
            rebase_every,
            collapse_collisions,
            collapse_rel_dt,
            scheme,
            shell,
            resort_every,
            _boundary.as_boundaries(boundaries),
            dim,
            driving,
            gravity,
            _roughness.as_roughness(roughness),
            transport,
            shear_rate,
        )
        rough = self.roughness.rough
        if state.spinning and not rough:
            raise InvalidParameterError(
                "the state's particles spin, but the run is smooth (roughness=None), which "
                "would drop the spins: give roughness=edmd.ConstantRoughness(beta), or zero the "
                "state's angular_velocities"
            )
        walled = bool(self.boundaries.axes(dim))
        if walled:
            self.boundaries.check_box(state.box, float(state.diameters.max()))
            hit = _boundary.wall_overlap(
                state.positions, state.diameters, state.box, self.boundaries, tol=1e-9
            )
            if hit is not None:
                i, k, upper = hit
                wall = self.boundaries.wall_at(k, upper)
                plane = state.box[k] - wall.offset(0.0) if upper else wall.offset(0.0)
                where = (
                    f"{plane:g}"
                    if wall.reach == 0
                    else f"{plane:g} (where the moving wall is at time 0)"
                )
                fix = (
                    f"place the particles with State.random(..., walls={'xyz'[k]!r})"
                    if wall.reach == 0
                    else "keep the particles clear of the wall's start (phase = 0 starts it at "
                    "its face) or make room for them"
                )
                raise InvalidStateError(
                    f"particle {i} reaches through the {'upper' if upper else 'lower'} wall of "
                    f"axis {'xyz'[k]}: its centre is at {state.positions[i, k]:.6g}, closer than "
                    f"its radius {0.5 * state.diameters[i]:g} to {where}; {fix}"
                )
        dmax = float(state.diameters.max())
        delta = 0.5 * self.shell * dmax
        if self.scheme == "auto":
            self.scheme = choose_scheme(n, dim, state.packing_fraction)
            if self.scheme == "neighbours" and state.box.min() < 3 * (dmax + 2.0 * delta):
                self.scheme = "cells"  # the box is too small for lists with this shell
        capacity = 0
        if self.scheme == "neighbours":
            ncell, cellw = grid_shape(state.box, dmax + 2.0 * delta)
            capacity = _list_capacity(n, state.box, dmax, delta)
            if np.any(ncell < 3):
                raise InvalidParameterError(
                    f"the box ({state.box.min():g} wide) is too small for neighbour lists with "
                    f"shell={self.shell:g}: it needs 3 cells of width {dmax + 2 * delta:g} per "
                    "axis; use a smaller shell or scheme='cells'"
                )
        else:
            ncell, cellw = grid_shape(state.box, cell_width(n, state.box, dmax))
        if np.any(ncell < 3):
            # State checks this
            raise InvalidParameterError("the box needs at least 3 cells per axis")
        ncells = int(np.prod(ncell))
        require_memory(
            simulation_bytes(n, dim, ncells, capacity, rough),
            f"a Simulation of {n} particles in {dim}D",
        )
        if max(n, ncells) >= np.iinfo(_INDEX).max:
            raise InvalidParameterError(
                f"{n} particles in {ncells} cells: the engine indexes particles and cells with "
                "32-bit integers (below 2**31); use fewer particles or a smaller box"
            )
        driven = self.driving is not None
        a = _E.allocate(
            n,
            dim,
            ncells,
            capacity=capacity,
            walled=walled,
            driven=driven,
            rough=rough,
            transport=self.transport,
        )
        # Engine particle k is the user's particle order[k]: particles are stored in a
        # space-filling (Morton) order of their cells, so that neighbours in space are
        # neighbours in memory. Every read-out maps back to the user's order.
        order = spatial_order(state.positions, cellw, ncell)
        a["order"][:] = order
        P = a["P"]
        P[:, _L.X : _L.X + dim] = state.positions[order]
        P[:, _L.V : _L.V + dim] = state.velocities[order]
        P[:, _L.D] = state.diameters[order]
        a["mass"][:] = state.masses[order]
        a["images"][:] = state.images[order]
        a["box"][:] = state.box
        a["ncell"][:], a["cellw"][:] = ncell, cellw
        a["params"][:] = self.model.lower()[1]
        a["roughness"][:] = self.roughness.lower(dim)
        if rough:
            a["spin"][:, 3 - state.angular_velocities.shape[1] :] = state.angular_velocities[order]
        a["wall_kind"][:], a["wall_params"][:] = self.boundaries.lower(dim)
        a["gravity"][:] = self.gravity
        a["shear"][0] = self.shear_rate
        a["rng"][:] = np.random.SeedSequence(_nonneg_int(seed, "seed")).generate_state(1, np.uint64)
        if self.driving is not None:
            a["kick_params"][:] = self.driving.lower()
            a["engine_of"][order] = np.arange(n)
        fs = a["fs"]
        fs[_E.SCALE] = 1.0
        # translational plus rotational: collisions take their losses from the sum
        fs[_E.ENERGY] = state.kinetic_energy + self._rotational_energy_of(a)
        fs[_E.MASS] = state.masses.sum()
        fs[_E.DMIN] = state.diameters.min()
        fs[_E.MOMENTUM : _E.MOMENTUM + 3] = _kept_momentum(state.masses, state.velocities)
        if self.transport:
            _transport.start(a["flux"], state.velocities, state.masses, 0.0)
        self._attach(a)
        if driven:
            _drive.start_kicks(0.0, self._ev, self._model.drive, 1.0)
        if not _loop.initialize(self._par, self._grid, self._nb, self._ev, self._cal):
            self._grow_lists()

    def _configure(
        self,
        model,
        n,
        rescale_every,
        rescale_temperature,
        rebase_every,
        collapse_collisions,
        collapse_rel_dt,
        scheme,
        shell,
        resort_every,
        boundaries,
        dim,
        driving=None,
        gravity=None,
        roughness=None,
        transport=False,
        shear_rate=0.0,
    ) -> None:
        """Validate and keep the run's settings (shared by a new run and a loaded one)."""
        self.model = model
        self.roughness = _roughness.Smooth() if roughness is None else roughness
        self.gravity = _gravity_vector(gravity, dim, boundaries)
        if driving is not None and not isinstance(driving, _driving.DrivingModel):
            raise InvalidParameterError(
                f"driving must be None, an edmd.WhiteNoise or an edmd.Andersen, got {driving!r}"
            )
        self.driving = driving
        if scheme not in SCHEMES:
            raise InvalidParameterError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        boundaries.check_dim(dim)
        self.boundaries = boundaries
        self.shear_rate = _shear_rate(shear_rate, dim, boundaries, self.gravity, driving, scheme)
        if boundaries.axes(dim) or driving is not None or self.shear_rate:
            if scheme == "neighbours":
                raise InvalidParameterError(
                    "walls and driving work with the cell scheme only: use scheme='cells' or 'auto'"
                )
            scheme = "cells"
        if isinstance(driving, _driving.WhiteNoise) and n < 2:
            raise InvalidParameterError("random kicks need at least 2 particles (they kick pairs)")
        self.scheme = scheme
        if shell is None:
            shell = DEFAULT_SHELL
        if (
            isinstance(shell, bool)
            or not isinstance(shell, (int, float))
            or not (math.isfinite(shell) and 0 < shell <= 10)
        ):
            raise InvalidParameterError(
                f"shell must be a number in (0, 10] (diameters), got {shell!r}"
            )
        self.shell = float(shell)
        self.rescale_every = (
            0 if rescale_every is None else _nonneg_int(rescale_every, "rescale_every")
        )
        if self.rescale_every and np.any(self.gravity):
            raise InvalidParameterError(
                "rescale_every cannot be combined with gravity (the field sets its own energy "
                "scale): drop rescale_every"
            )
        if self.rescale_every and self.shear_rate:
            raise InvalidParameterError(
                "rescale_every is for cooling runs; a sheared gas reaches its own steady state "
                "(drop rescale_every or the shear)"
            )
        if self.rescale_every and driving is not None:
            raise InvalidParameterError(
                "rescale_every is for cooling runs; a driven gas reaches its own steady state "
                "(drop rescale_every or the driving)"
            )
        if self.rescale_every and not (
            math.isfinite(rescale_temperature) and rescale_temperature > 0
        ):
            raise InvalidParameterError(
                f"rescale_temperature must be positive and finite, got {rescale_temperature!r}"
                " (a state at rest cannot be rescaled: give rescale_temperature=)"
            )
        self.rescale_temperature = float(rescale_temperature)
        self.rebase_every = (
            max(16 * n, 1 << 14)
            if rebase_every is None
            else _nonneg_int(rebase_every, "rebase_every")
        )
        self.collapse_collisions = _nonneg_int(collapse_collisions, "collapse_collisions")
        if not (collapse_rel_dt >= 0 and math.isfinite(collapse_rel_dt)):
            raise InvalidParameterError(f"collapse_rel_dt must be >= 0, got {collapse_rel_dt!r}")
        self.collapse_rel_dt = float(collapse_rel_dt)
        # generous: a very dilute gas makes ~2 λ/σ cell crossings between two collisions
        self.idle_limit = 10_000_000 + 100 * n
        self.resort_every = (
            default_resort_every(n)
            if resort_every is None
            else _nonneg_int(resort_every, "resort_every")
        )
        if not isinstance(transport, (bool, np.bool_)):
            raise InvalidParameterError(f"transport must be True or False, got {transport!r}")
        self.transport = bool(transport)
        if self.transport:
            clash = [
                name
                for name, on in (
                    ("walls", bool(boundaries.axes(dim))),
                    ("driving", driving is not None),
                    ("gravity", bool(np.any(self.gravity))),
                    ("rescale_every", self.rescale_every > 0),
                    ("roughness", self.roughness.rough),
                    ("shear", self.shear_rate != 0.0),
                )
                if on
            ]
            if clash:
                # rough particles would need the spins' share of the fluxes (an asymmetric
                # stress, rotational energy in the heat flux), which is not accumulated yet
                raise InvalidParameterError(
                    f"transport=True needs a periodic box of smooth particles in which only "
                    f"collisions change velocities; drop {' and '.join(clash)} or transport"
                )
        self._kind = int(self.model.lower()[0])
        self.observers = []
        self.checkpoint_extra = {}  # what a loaded checkpoint carried beside the run

    def _attach(self, arrays: dict) -> None:
        """Take ``arrays`` (by the names of :data:`edmd.engine.state.FIELDS`) as the engine
        state and build the named groups over them that the kernels receive."""
        self._a = arrays
        listed = arrays["nbr"].shape[1] > 0
        # derived, not stored, so that a loaded run derives the values its writer did
        self._skin = 0.0 if listed else _skin_of(arrays)
        delta = 0.5 * self.shell * float(arrays["P"][:, _L.D].max()) if listed else 0.0
        (self._par, self._grid, self._nb, self._ev, self._cal, self._sc, self._model) = _E.groups(
            arrays, self._skin, self._kind, delta
        )

    def _grow_lists(self) -> None:
        """Double the neighbour lists' capacity until every list fits, and restart them all
        from the current positions (all particles synchronised to the engine's time, which
        becomes the time origin; the true time is that of the event that overflowed)."""
        a, fs = self._a, self._a["fs"]
        fs[_E.TRUE_NOW] = fs[_E.BASE] + fs[_E.SCALE] * fs[_E.T_NOW]
        _loop.rebase(fs[_E.T_NOW], self._par, self._grid, self._cal, self._sc, self._ev)
        _loop.wrap_records(self._par, a["box"])
        capacity = a["nbr"].shape[1]
        while True:
            capacity *= 2
            a.update(_E.allocate(self.n, self.dim, 0, _E.Neighbours, capacity=capacity))
            self._attach(a)
            if _loop.initialize(self._par, self._grid, self._nb, self._ev, self._cal):
                return

    # ------------------------------------------------------------------ running
    def run(self, collisions: int | None = None, time: float | None = None) -> Simulation:
        """Advance by ``collisions`` more pair collisions or ``time`` more time, whichever is
        reached first (at least one is required). A time stop lands exactly on the requested
        time. Returns self. :meth:`run_until` takes absolute targets instead."""
        if collisions is None and time is None:
            raise InvalidParameterError("run needs collisions= or time= (or both)")
        stop_c = _NO_LIMIT
        stop_t = math.inf
        if collisions is not None:
            stop_c = self.collisions + _nonneg_int(collisions, "collisions")
        if time is not None:
            stop_t = self.time + _time_value(time, "time")
        self._run_until(stop_c, stop_t)
        return self

    def run_until(self, collisions: int | None = None, time: float | None = None) -> Simulation:
        """Advance until the total collision count reaches ``collisions`` or the total time
        reaches ``time``, whichever comes first (at least one is required). A time stop lands
        exactly on ``time``; a target already reached does nothing. Returns self."""
        if collisions is None and time is None:
            raise InvalidParameterError("run_until needs collisions= or time= (or both)")
        stop_c = _NO_LIMIT if collisions is None else _nonneg_int(collisions, "collisions")
        stop_t = math.inf if time is None else _time_value(time, "time")
        if self.collisions >= stop_c or self.time >= stop_t:
            return self
        self._run_until(stop_c, stop_t)
        return self

    def attach(self, observer) -> Simulation:
        """Call ``observer(sim)`` at the instants it asks for during later runs.

        An observer has a method ``next_trigger(sim) -> (collisions, time)`` giving the absolute
        collision count and/or absolute time of its next sample (``None`` for either means no
        such trigger), and is called as ``observer(sim)`` when the run reaches it. The run stops
        exactly there; a stop never changes the trajectory. See :mod:`edmd.observe`.
        """
        if not (callable(observer) and hasattr(observer, "next_trigger")):
            raise InvalidParameterError(
                "an observer must be callable and have next_trigger(sim) -> (collisions, time)"
            )
        self.observers.append(observer)
        return self

    def detach(self, observer) -> None:
        self.observers.remove(observer)

    def _due(self, observer) -> bool:
        nc, nt = observer.next_trigger(self)
        return (nc is not None and self.collisions >= nc) or (nt is not None and self.time >= nt)

    def _run_until(self, stop_c: int, stop_t: float) -> int:
        """Run to absolute targets, stopping at observer triggers; returns the final STOP_* code."""
        while True:
            for obs in self.observers:
                # an observer asking for an instant already passed records now (at most once)
                if self._due(obs):
                    obs(self)
            target_c, target_t = stop_c, stop_t
            for obs in self.observers:
                nc, nt = obs.next_trigger(self)
                if nc is not None:
                    target_c = min(target_c, int(nc))
                if nt is not None:
                    target_t = min(target_t, float(nt))
            code = self._advance(target_c, target_t)
            for obs in self.observers:
                if self._due(obs):
                    obs(self)
            if self.collisions >= stop_c or (code == _loop.STOP_TIME and self.time >= stop_t):
                return code

    def _advance(self, stop_c: int, stop_t: float) -> int:
        """One compiled call, at most CHUNK collisions."""
        target = min(stop_c, self.collisions + CHUNK)
        limits = _E.Limits(
            target,
            stop_t,
            self.rebase_every,
            self.rescale_every,
            self.rescale_temperature,
            self.collapse_collisions,
            self.collapse_rel_dt,
            self.idle_limit if stop_c < _NO_LIMIT else 0,
            self.resort_every,
        )
        code = _loop.run_loop(
            self._par, self._grid, self._nb, self._ev, self._cal, self._sc, self._model, limits
        )
        if code == _loop.STOP_OVERFLOW:
            self._grow_lists()
        if code == _loop.STOP_RESORT:
            resort(self._a)
        if code == _loop.STOP_IDLE:
            # in an inelastic gas this is the collapse that the burst detector did not catch
            # first: the collisions stopped because a cluster went rigid
            error = SimulationError if self.model.elastic else InelasticCollapseError
            raise error(
                f"no collision in the last {self.idle_limit} events (time {self.time:.6g}, "
                f"{self.collisions} collisions): the particles fly without meeting, e.g. a "
                "cluster that moves rigidly after an inelastic collapse. Run for a time instead "
                "of a collision count, or use edmd.TC / edmd.Viscoelastic to avoid collapse"
            )
        if code == _loop.STOP_COLLAPSE:
            i, j = int(self._sc.ist[_E.BAD_I]), int(self._sc.ist[_E.BAD_J])
            raise InelasticCollapseError(
                f"inelastic collapse at time {self.time:.6g} after {self.collisions} collisions: "
                f"particles {i} and {j} took part in more than {self.collapse_collisions} "
                f"collisions in a row, each within {self.collapse_rel_dt:g} x (diameter / rms "
                "speed) of the previous one (McNamara & Young 1992). The run stopped instead of "
                "hanging; its state before the pile-up is kept. Use restitution=edmd.TC(eps, tc) "
                "with tc ~ 1e-4 mean free times, or edmd.Viscoelastic(...), whose restitution "
                "tends to 1 for slow impacts."
            )
        if code == _loop.STOP_BREAKDOWN:
            raise SimulationError(
                f"floating-point breakdown at time {self.time:.6g}: an event time is NaN, most "
                "likely because velocities underflowed in a long cooling run; use "
                "rescale_every= to keep engine velocities at a fixed temperature"
            )
        if code == _loop.STOP_NO_EVENTS:
            raise SimulationError(
                "no further events: no pair will ever collide (all particles at rest?); "
                "give the particles velocities or run for a time instead"
            )
        return code

    # ------------------------------------------------------------------ read-outs
    @property
    def n(self) -> int:
        return self._a["P"].shape[0]

    @property
    def dim(self) -> int:
        return self._a["box"].shape[0]

    @property
    def time(self) -> float:
        """Total simulated (true) time."""
        return float(self._a["fs"][_E.TRUE_NOW])

    @property
    def collisions(self) -> int:
        """Total number of pair collisions C."""
        return int(self._a["ist"][_E.COLLISIONS])

    @property
    def collisions_per_particle(self) -> float:
        """c = 2 C / N."""
        return 2.0 * self.collisions / self.n

    @property
    def counters(self) -> Counters:
        ist = self._a["ist"]
        return Counters(
            int(ist[_E.COLLISIONS]),
            int(ist[_E.EVENTS]),
            int(ist[_E.CROSSINGS]),
            int(ist[_E.STALE]),
            int(ist[_E.RESCALES]),
            int(ist[_E.REBASES]),
        )

    @property
    def virial_sum(self) -> float:
        """Σ over all collisions of σ_ij |Δp| (true units); P V = N T + virial / (d τ)."""
        return float(self._a["fs"][_E.VIRIAL])

    @property
    def dissipated_energy(self) -> float:
        """Total kinetic energy lost in inelastic collisions (true units)."""
        return float(self._a["fs"][_E.DISSIPATED])

    @property
    def helfand(self) -> HelfandMoments:
        """The Einstein–Helfand moments at :attr:`time` (:class:`HelfandMoments`; needs
        ``Simulation(..., transport=True)``). Reading them changes nothing."""
        if not self.transport:
            raise InvalidParameterError(
                "this Simulation does not track transport: build it with transport=True"
            )
        f, d, now = self._a["flux"], self.dim, self.time
        T = _transport
        dt = now - f[T.LAST]
        kin = (f[T.KIN_INT : T.KIN_INT + 9] + f[T.KIN : T.KIN + 9] * dt).reshape(3, 3)[:d, :d]
        heat_kin = (f[T.HEAT_INT : T.HEAT_INT + 3] + f[T.HEAT : T.HEAT + 3] * dt)[:d]
        coll = f[T.COLL : T.COLL + 9].reshape(3, 3)[:d, :d]
        heat_coll = f[T.HEAT_COLL : T.HEAT_COLL + 3][:d]
        masses = self._a["mass"]
        total_mass = masses.sum()
        momentum = masses @ self._a["P"][:, _L.V : _L.V + d] / self.velocity_scale
        u = momentum / total_mass
        elapsed = now - f[T.START]
        # the centre-of-mass frame: c = v − U (VALIDATION.md; derivation in the docstring of
        # edmd.analysis.transport): ∫Σ m c c = ∫K − M U U t, ∫Σ ½ m c² c = ∫H − (∫K) U
        # − ½ tr(∫K) U + M |U|² U t; the transfers: Δp is frame-free, ΔE shifts by U·Δp
        stress = kin - total_mass * np.outer(u, u) * elapsed + coll
        heat = (
            heat_kin
            - kin @ u
            - 0.5 * np.trace(kin) * u
            + total_mass * (u @ u) * u * elapsed
            + heat_coll
            - u @ coll
        )
        return HelfandMoments(now, stress, heat)

    def restart_helfand(self) -> None:
        """Start the Einstein–Helfand integrals (:attr:`helfand`) afresh at the current time.

        A freely cooling run needs it: its fluxes fall with the temperature, so after a few
        hundred collisions per particle the increments of integrals kept since the start are
        lost in their round-off. :class:`edmd.observe.FluxLog` calls it at each sample. The
        trajectory is untouched."""
        if not self.transport:
            raise InvalidParameterError(
                "this Simulation does not track transport: build it with transport=True"
            )
        masses = self._user_order(self._a["mass"])
        _transport.start(self._a["flux"], self.velocities, masses, self.time)

    def _per_wall(self, name, dtype) -> np.ndarray:
        """A wall array as (d, 2): [axis, 0 lower / 1 upper wall]; zeros on periodic axes."""
        a = self._a[name]
        out = np.zeros((self.dim, 2), dtype)
        if a.shape[0]:
            out[:] = a.reshape(self.dim, 2)
        return out

    @property
    def wall_impulse(self) -> np.ndarray:
        """Normal momentum each wall has taken up since the start (true units), shape (d, 2):
        [axis, lower/upper]. Over a time τ the pressure on a wall is its increase / (τ A), A
        the wall's area (the product of the other box lengths)."""
        return self._per_wall("wall_impulse", np.float64)

    @property
    def wall_work(self) -> np.ndarray:
        """Kinetic energy each wall has put into the gas since the start (true units; negative:
        taken out), shape (d, 2)."""
        return self._per_wall("wall_work", np.float64)

    @property
    def wall_hits(self) -> np.ndarray:
        """Particles that have hit each wall since the start, shape (d, 2)."""
        return self._per_wall("wall_hits", np.int64)

    @property
    def potential_energy(self) -> float:
        """−Σ m g·r of the positions now, r in [0, L) (0 without gravity; true units)."""
        if not np.any(self.gravity):
            return 0.0
        pos = self.positions_now()
        return float(-np.sum(self._user_order(self._a["mass"]) * (pos @ self.gravity)))

    @property
    def kick_work(self) -> float:
        """Kinetic energy the random kicks have put in since the start (true units)."""
        return float(self._a["kick_work"][0])

    @property
    def kicks(self) -> int:
        """Random kicks (pairs of particles kicked) since the start."""
        return int(self._a["kicks"][0])

    @property
    def shear_offset(self) -> float:
        """δ = γ̇ L_y t modulo L_x: how far the row of images above the box is shifted along x
        now (0 without shear; :mod:`edmd.engine.shear`)."""
        box = self._a["box"]
        return float((self.shear_rate * box[1] * self.time) % box[0])

    @property
    def shear_work(self) -> float:
        """Kinetic energy the Lees–Edwards boundary has put in since the start (true units):
        the viscous heating, which in a steady sheared granular gas the collisions dissipate."""
        return float(self._a["shear"][1])

    @property
    def shear_transfer(self) -> float:
        """Π = Σ over all collisions of (r_i − r_j)_x Δp_{i,y} (true units): over a time τ the
        collisional part of the shear stress P_xy is ΔΠ / (V τ)
        (:func:`edmd.analysis.shear.shear_stress`)."""
        return float(self._a["shear"][2])

    def streaming_velocity(self, y) -> np.ndarray:
        """The imposed mean flow u_x(y) = γ̇ (y − L_y/2) at heights ``y`` (true units)."""
        return self.shear_rate * (np.asarray(y, np.float64) - 0.5 * self._a["box"][1])

    @property
    def peculiar_velocities(self) -> np.ndarray:
        """Velocities relative to the imposed flow, c = v − u_x(y) e_x (user's order, true
        units; the velocities themselves without shear)."""
        if not self.shear_rate:
            return self.velocities
        st = self.state
        c = st.velocities
        c[:, 0] -= self.streaming_velocity(st.positions[:, 1])
        return c

    @property
    def velocity_scale(self) -> float:
        """S: engine velocities are S × true velocities (1 unless rescaling is on)."""
        return float(self._a["fs"][_E.SCALE])

    @property
    def particle_collisions(self) -> np.ndarray:
        """Collisions each particle took part in, wall hits included (user's particle order)."""
        return self._user_order(self._a["ncoll"])

    def _user_order(self, engine_array: np.ndarray) -> np.ndarray:
        out = np.empty_like(engine_array)
        out[self._a["order"]] = engine_array
        return out

    def positions_now(self) -> np.ndarray:
        """Positions synchronised to ``self.time`` (user's order), unwrapped: in [0, L) up to
        round-off in the cell scheme, up to shell/2 diameters outside it with neighbour lists;
        ``state`` wraps them exactly and counts the images."""
        P, d, now = self._a["P"], self.dim, self._a["fs"][_E.T_NOW]
        dt = now - P[:, _L.T]
        fall = 0.5 * self._a["gravity"] * now * now  # the falling frame's offset
        return self._user_order(P[:, _L.X : _L.X + d] + P[:, _L.V : _L.V + d] * dt[:, None] + fall)

    @property
    def state(self) -> State:
        """A copy of the system synchronised to ``self.time`` (true velocities)."""
        a = self._a
        n, d = self.n, self.dim
        pos, vel, img = np.empty((n, d)), np.empty((n, d)), np.empty((n, d), np.int64)
        # one compiled pass, no temporaries: a read-out of 10⁷ particles costs only its result
        _loop.read_state(self._par, self._grid, self._sc, pos, vel, img)
        spins = self.angular_velocities if self.roughness.rough else None
        return State._trusted(
            pos,
            vel,
            a["box"].copy(),
            self._user_order(a["P"][:, _L.D]),
            self._user_order(a["mass"]),
            img,
            spins,
        )

    @property
    def angular_velocities(self) -> np.ndarray:
        """True angular velocities (user's order, a new array): (N, 1) ω_z in 2D, (N, 3) in 3D;
        zeros for smooth particles."""
        a = self._a
        cols = 1 if self.dim == 2 else 3
        if a["spin"].shape[0] == 0:
            return np.zeros((self.n, cols))
        return self._user_order(a["spin"][:, 3 - cols :] / a["fs"][_E.SCALE])

    @property
    def moments_of_inertia(self) -> np.ndarray:
        """I_i = q m_i (σ_i/2)² (user's order), q the roughness model's inertia factor (for
        smooth particles that of a uniform disk or sphere, which no collision uses)."""
        q = self.roughness.shape_factor(self.dim)
        a = self._a
        return self._user_order(q * a["mass"] * (0.5 * a["P"][:, _L.D]) ** 2)

    @staticmethod
    def _rotational_energy_of(a) -> float:
        """Σ I ω²/2 of the engine arrays ``a``, in engine units (0 for smooth particles)."""
        spin = a["spin"]
        if spin.shape[0] == 0:
            return 0.0
        inertia = a["roughness"][2] * a["mass"] * (0.5 * a["P"][:, _L.D]) ** 2
        return float(0.5 * np.sum(inertia * np.sum(spin * spin, axis=1)))

    @property
    def translational_temperature(self) -> float:
        """T_tr = Σ m (v − V_cm)² / (d N) of the true velocities now (k_B = 1), the
        temperature of :attr:`State.temperature`."""
        v, m = self.peculiar_velocities, self._a["mass"]
        m = self._user_order(m)
        dv = v - (m @ v) / m.sum()
        return float(np.sum(m[:, None] * dv * dv) / (self.dim * self.n))

    @property
    def rotational_temperature(self) -> float:
        """T_rot = Σ I ω² / (f N), f = 1 rotational degree of freedom per disk (2D), 3 per
        sphere (3D); 0 for smooth particles."""
        f = 1 if self.dim == 2 else 3
        scale = self._a["fs"][_E.SCALE]
        return 2.0 * self._rotational_energy_of(self._a) / (scale * scale * f * self.n)

    @property
    def velocities(self) -> np.ndarray:
        """True velocities (user's order, a new array); cheaper than ``state`` (except under
        shear, where they are those of ``state``: a particle past the sliding boundary by the
        skin is mapped back to its primary)."""
        a = self._a
        if self.shear_rate:
            return self.state.velocities
        g_t = a["gravity"] * a["fs"][_E.T_NOW]  # the falling frame's velocity (0: no gravity)
        return self._user_order((a["P"][:, _L.V : _L.V + self.dim] + g_t) / a["fs"][_E.SCALE])

    # ------------------------------------------------------------------ checkpoints
    def _meta(self) -> dict:
        return {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "edmd_version": __version__,
            "model": self.model.to_dict(),
            "kind": self._kind,
            "rescale_every": self.rescale_every,
            "rescale_temperature": self.rescale_temperature,
            "rebase_every": self.rebase_every,
            "collapse_collisions": self.collapse_collisions,
            "collapse_rel_dt": self.collapse_rel_dt,
            "n": self.n,
            "dim": self.dim,
            "scalars": {"fs": list(_E.REALS), "ist": list(_E.COUNTS)},
            "scheme": self.scheme,
            "shell": self.shell,
            "resort_every": self.resort_every,
            "boundaries": self.boundaries.to_dict(),
            "driving": None if self.driving is None else self.driving.to_dict(),
            "gravity": self.gravity.tolist(),
            "roughness": self.roughness.to_dict(),
            "transport": self.transport,
            "shear_rate": self.shear_rate,
        }

    def save(self, path, extra: dict | None = None) -> None:
        """Write an exact checkpoint (NumPy .npz + JSON metadata, no pickle), atomically:
        the file is written beside ``path`` and renamed, so a crash never leaves half a file.
        ``extra`` is JSON-able metadata stored alongside (e.g. by observers or the CLI)."""
        path = os.fspath(path)
        meta = self._meta()
        meta["extra"] = extra or {}
        arrays = {k: self._a[k] for k in _E.NAMES}
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
        with atomic_file(path, "wb") as f:
            np.savez(f, **arrays)

    @staticmethod
    def read_checkpoint(path) -> tuple[dict, dict]:
        """(metadata, arrays) of a checkpoint, fully validated; raises CheckpointError."""
        path = os.fspath(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            # NumPy's message for pickled data suggests loading it unsafely: never quote it
            why = (
                "it holds pickled Python objects, which edmd never writes and never loads"
                if "pickle" in str(exc)
                else exc
            )
            raise CheckpointError(
                f"{path} is not a readable edmd checkpoint (truncated or another format): {why}"
            ) from None
        if "meta" not in data:
            raise CheckpointError(f"{path} is not an edmd checkpoint: it has no metadata")
        try:
            meta = json.loads(bytes(data.pop("meta")).decode())
        except (ValueError, UnicodeDecodeError):
            raise CheckpointError(f"{path}: the checkpoint metadata is corrupt") from None
        if meta.get("format") != CHECKPOINT_FORMAT:
            raise CheckpointError(f"{path} is not an edmd checkpoint")
        if meta.get("version") not in CHECKPOINT_READS:
            raise CheckpointError(
                f"{path} has checkpoint format version {meta.get('version')}; this edmd reads "
                f"versions {', '.join(map(str, CHECKPOINT_READS))}"
            )
        if meta["version"] == 2:
            _from_v2(data)
        if meta["version"] in (2, 3):
            _from_v3(data)
        if meta["version"] in (2, 3, 4):
            _from_v4(data)
        if meta["version"] in (2, 3, 4, 5):
            _from_v5(data)
        if meta["version"] in (2, 3, 4, 5, 6):
            _from_v6(data)
        if meta["version"] in (2, 3, 4, 5, 6, 7):
            _from_v7(data)
        if meta["version"] in (2, 3, 4, 5, 6, 7, 8):
            _from_v8(data)
        if meta["version"] in (2, 3, 4, 5, 6, 7, 8, 9):
            _from_v9(data)
        if meta["version"] in (2, 3, 4, 5, 6, 7, 8, 9, 10):
            _from_v10(data, meta)
        if meta["version"] in (2, 3, 4, 5, 6, 7, 8, 9, 10, 11):
            _from_v11(data)
        try:
            n, dim = int(meta["n"]), int(meta["dim"])
        except (KeyError, TypeError, ValueError):
            raise CheckpointError(f"{path}: the checkpoint metadata lacks n and dim") from None
        names = meta.get("scalars", {"fs": list(_E.REALS), "ist": list(_E.COUNTS)})
        if names != {"fs": list(_E.REALS), "ist": list(_E.COUNTS)}:
            raise CheckpointError(
                f"{path}: its scalars are {names}, this edmd's are fs {list(_E.REALS)} and ist "
                f"{list(_E.COUNTS)}: the file was written by an incompatible edmd"
            )
        problem = _E.check_arrays(data, n, dim) or check_state(data, n, dim)
        if problem:
            raise CheckpointError(f"{path}: {problem}")
        return meta, data

    @classmethod
    def load(cls, path) -> Simulation:
        """A Simulation continuing exactly where ``save`` left it."""
        meta, data = cls.read_checkpoint(path)
        sim = cls.__new__(cls)
        try:
            sim._configure(
                _restitution.from_dict(meta["model"]),
                int(meta["n"]),
                meta["rescale_every"],
                meta["rescale_temperature"],
                meta["rebase_every"],
                meta["collapse_collisions"],
                meta["collapse_rel_dt"],
                meta.get("scheme", "cells"),
                meta.get("shell", DEFAULT_SHELL),
                meta.get("resort_every", 0),
                _boundary.Boundaries.from_dict(meta.get("boundaries", {})),
                int(meta["dim"]),
                _driving.driving_from_dict(meta.get("driving")),
                meta.get("gravity"),
                _roughness.from_dict(meta.get("roughness")),
                bool(meta.get("transport", False)),
                meta.get("shear_rate", 0.0),
            )
        except (KeyError, TypeError, ValueError) as exc:
            # InvalidParameterError is a ValueError: a setting no Simulation accepts
            raise CheckpointError(
                f"{path}: the checkpoint's run settings are invalid: {exc}"
            ) from None
        if sim._kind != int(meta["kind"]):
            raise CheckpointError(
                f"{path}: the restitution model {meta['model']} does not "
                f"lower to the kind {meta['kind']} the file records"
            )
        dim = int(meta["dim"])
        kind, params = sim.boundaries.lower(dim)
        if not (
            np.array_equal(kind, data["wall_kind"]) and np.array_equal(params, data["wall_params"])
        ):
            raise CheckpointError(
                f"{path}: the boundaries {meta.get('boundaries', {})} do not lower to the "
                f"walls the file's arrays hold ({data['wall_kind'].tolist()}, "
                f"{data['wall_params'].tolist()}) in {dim}D"
            )
        if not np.array_equal(sim.gravity, data["gravity"]):
            raise CheckpointError(
                f"{path}: the gravity {meta.get('gravity')} of the metadata "
                f"is not the file's {data['gravity'].tolist()}"
            )
        lowered = np.zeros(3) if sim.driving is None else sim.driving.lower()
        if not np.array_equal(lowered, data["kick_params"]) or (sim.driving is None) != (
            data["kick_at"].shape[0] == 0
        ):
            raise CheckpointError(
                f"{path}: the driving {meta.get('driving')} does not match the kick arrays "
                f"(parameters {data['kick_params'].tolist()}, "
                f"{data['kick_at'].shape[0]} kick clocks)"
            )
        if not np.array_equal(sim.roughness.lower(dim), data["roughness"]):
            raise CheckpointError(
                f"{path}: the roughness {meta.get('roughness')} does not lower to the file's "
                f"array {data['roughness'].tolist()} in {dim}D"
            )
        if sim.transport != (data["flux"].shape[0] > 0):
            raise CheckpointError(
                f"{path}: the metadata says transport={sim.transport}, but the file holds "
                f"{data['flux'].shape[0]} transport integrals"
            )
        if sim.shear_rate != float(data["shear"][0]):
            raise CheckpointError(
                f"{path}: the metadata's shear_rate {meta.get('shear_rate', 0.0)} is not the "
                f"file's {float(data['shear'][0])}"
            )
        sim._attach(_E.adopt(data))
        sim.checkpoint_extra = meta.get("extra", {})
        return sim

    def __repr__(self):
        return (
            f"Simulation(n={self.n}, dim={self.dim}, model={self.model}, time={self.time:.6g}, "
            f"collisions={self.collisions})"
        )
