"""Ensembles and parameter sweeps on Dask: the Python functions behind ``edmd sweep`` and
``edmd sweep-report``.

A sweep file (TOML) names a base run config, the parameters to vary and the number of seeds::

    base = "configs/thermalization_sweep_base.toml"   # relative to this file; or a [base] table
    seed = 2019            # one seed: the run seeds are derived from it (SeedSequence.spawn)
    seeds = 5              # replicas per parameter point
    seed_key = "system.seed"    # the config key that receives each replica's seed (default)

    [grid]                 # cartesian product of every list (dotted config keys)
    "system.packing_fraction" = [0.05, 0.1, 0.2]

    [[points]]             # and/or explicit points; each point is combined with the grid
    "model.restitution" = 0.9

    [analysis]             # optional: the thermalization criterion (band in SE, hold in c)
    band = 3.0
    hold = 5.0
    analyze = true         # also record edmd.analyze.analyze_directory's numbers (slower)

The runs are the product points × grid × seeds (no ``points``: the grid alone; no ``grid``:
the points alone). Replica k of every parameter point gets the same seed
``SeedSequence(seed).spawn(seeds)[k].generate_state(1)[0]`` (common random numbers: the
differences between points are not blurred by different initial states).

Workspace (signac's layout, so ``signac.get_project(out_dir)`` opens it unchanged)::

    out_dir/.signac/config                      signac project marker (schema_version = 2)
    out_dir/sweep.json                          the expanded sweep (base config, runs)
    out_dir/workspace/<id>/signac_statepoint.json
    out_dir/workspace/<id>/config.toml ... checkpoint.npz   the run (edmd.runner layout)
    out_dir/workspace/<id>/edmd_done.json       completion marker: status, wall time, results
    out_dir/results.parquet, results.csv        a row per run
    out_dir/summary.parquet, summary.csv        a row per parameter point: mean ± SE over seeds

``<id>`` is signac's job id: the MD5 of ``json.dumps(statepoint, sort_keys=True)``. The state
point holds the varied parameters as a nested dict (``{"system": {"packing_fraction": 0.3,
"seed": 123}}``) plus ``"replica"``; floats are rounded to 12 significant digits first, so
0.3 and 0.30000000000000004 are one run.

Re-running a sweep skips runs whose marker says ``finished``, resumes runs that have a
checkpoint but no marker (bit-identically, :func:`edmd.runner.resume_directory`) and retries
failed ones. A run that raises, or whose worker dies, is retried up to ``retries`` times; an
invalid config (:class:`~edmd.io.config.ConfigError`, deterministic) is recorded as failed at
once. Neither stops the other runs.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
import tempfile
import time
import tomllib
import traceback

import numpy as np

from .analysis.result import mean_over_seeds
from .errors import EdmdError, SweepError
from .io import thermo as _thermo
from .io.files import atomic_file, atomic_write_text

__all__ = ["run_sweep", "sweep_report", "load_sweep", "SweepResult", "SweepError", "Sweep",
           "job_id", "normalize", "DONE_FILE", "STATEPOINT_FILE"]

DONE_FILE = "edmd_done.json"
STATEPOINT_FILE = "signac_statepoint.json"
SWEEP_FILE = "sweep.json"
RESULTS = "results"
SUMMARY = "summary"
SIGNIFICANT_DIGITS = 12
_SWEEP_KEYS = {"base", "seed", "seeds", "seed_key", "grid", "points", "analysis", "name"}


# --------------------------------------------------------------------------------- state points
def normalize(x):
    """A JSON value with every float rounded to 12 significant digits (integers, strings,
    booleans unchanged; dicts and lists recursively)."""
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if not math.isfinite(x):
            raise SweepError(f"sweep parameters must be finite numbers, got {x}")
        y = float(f"{x:.{SIGNIFICANT_DIGITS}g}")
        return 0.0 if y == 0 else y
    if isinstance(x, dict):
        return {str(k): normalize(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [normalize(v) for v in x]
    raise SweepError(f"cannot use a {type(x).__name__} as a sweep parameter: {x!r}")


def job_id(statepoint: dict) -> str:
    """signac's job id of a (normalised) state point: MD5 of its sorted-key JSON."""
    blob = json.dumps(statepoint, sort_keys=True)
    return hashlib.md5(blob.encode()).hexdigest()


def _set_dotted(d: dict, key: str, value) -> None:
    parts = key.split(".")
    for p in parts[:-1]:
        nxt = d.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise SweepError(f"cannot set {key!r}: {p!r} is not a table")
        d = nxt
    d[parts[-1]] = value


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _merge(dst: dict, src: dict) -> dict:
    for k, v in src.items():
        if isinstance(v, dict) and isinstance(dst.get(k), dict):
            _merge(dst[k], v)
        else:
            dst[k] = copy.deepcopy(v)
    return dst


# --------------------------------------------------------------------------------- sweep files
@dataclasses.dataclass
class Run:
    """One run of a sweep: its state point, id, parameters (dotted keys) and config dict."""

    id: str
    statepoint: dict
    parameters: dict
    seed: int
    replica: int
    config: dict


@dataclasses.dataclass
class Sweep:
    """An expanded sweep file."""

    base: dict
    seed: int
    seeds: int
    seed_key: str
    parameter_keys: list
    runs: list
    analysis: dict
    source: str | None = None
    name: str = "sweep"

    def to_dict(self) -> dict:
        return {"name": self.name, "source": self.source, "base": self.base, "seed": self.seed,
                "seeds": self.seeds, "seed_key": self.seed_key,
                "parameter_keys": self.parameter_keys, "analysis": self.analysis,
                "runs": [{"id": r.id, "statepoint": r.statepoint} for r in self.runs]}


def _derive_seeds(seed: int, n: int) -> list[int]:
    return [int(c.generate_state(1, dtype=np.uint32)[0])
            for c in np.random.SeedSequence(seed).spawn(n)]


def _read_toml(path: str, missing: str, invalid: str) -> dict:
    """A TOML file as a dict; SweepError with the given messages when absent or invalid."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise SweepError(missing) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{invalid}: {exc}") from None


def load_sweep(sweep) -> Sweep:
    """Read a sweep file (path) or dict and expand it into its runs (see the module docstring).
    Raises :class:`SweepError` for a malformed sweep (the run configs are validated later, per
    run)."""
    source, where = None, os.getcwd()
    if isinstance(sweep, dict):
        spec = copy.deepcopy(sweep)
    else:
        source = os.path.abspath(os.fspath(sweep))
        where = os.path.dirname(source)
        spec = _read_toml(source, f"there is no sweep file {source}", f"{source}: not valid TOML")
    unknown = set(spec) - _SWEEP_KEYS
    if unknown:
        raise SweepError(f"unknown sweep key(s) {sorted(unknown)}; a sweep file has "
                         f"{sorted(_SWEEP_KEYS)}")
    base = spec.get("base", {})
    if isinstance(base, str):
        path = base if os.path.isabs(base) else os.path.join(where, base)
        base = _read_toml(path, f"the base config {path} does not exist",
                          f"the base config {path} is not valid TOML")
    elif not isinstance(base, dict):
        raise SweepError("base must be a path to a run config or an inline table")
    seed = spec.get("seed", 0)
    n_seeds = spec.get("seeds", 1)
    for k, v in (("seed", seed), ("seeds", n_seeds)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "seed" else 1):
            raise SweepError(f"{k} must be an integer >= {0 if k == 'seed' else 1}, got {v!r}")
    seed_key = spec.get("seed_key", "system.seed")
    grid = spec.get("grid", {})
    points = spec.get("points", [])
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise SweepError("[grid] maps dotted config keys to non-empty lists of values")
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise SweepError("points must be a list of tables ([[points]])")
    for key in list(grid) + [k for p in points for k in _flatten(p)]:
        if key == seed_key:
            raise SweepError(f"{seed_key} is set per replica from `seed`; do not vary it")
    grid_keys = list(grid)
    combos = [dict(zip(grid_keys, vals)) for vals in itertools.product(*grid.values())]
    point_list = [_flatten(p) for p in points] or [{}]
    analysis = {"band": 3.0, "hold": 5.0, "analyze": True}
    extra = spec.get("analysis", {})
    if not isinstance(extra, dict) or set(extra) - set(analysis):
        raise SweepError(f"[analysis] takes {sorted(analysis)}, got {extra!r}")
    analysis.update(extra)
    seeds = _derive_seeds(seed, n_seeds)

    runs, seen, keys = [], set(), []
    for p in point_list:
        for g in combos:
            params = {**p, **g}
            for k in params:
                if k not in keys:
                    keys.append(k)
            for rep, s in enumerate(seeds):
                sp: dict = {}
                for k, v in params.items():
                    _set_dotted(sp, k, normalize(v))
                _set_dotted(sp, seed_key, s)
                sp["replica"] = rep
                jid = job_id(sp)
                if jid in seen:
                    continue
                seen.add(jid)
                cfg = copy.deepcopy(base)
                _merge(cfg, {k: v for k, v in sp.items() if k != "replica"})
                runs.append(Run(jid, sp, {k: normalize(v) for k, v in params.items()}, s, rep,
                                cfg))
    return Sweep(base=base, seed=seed, seeds=n_seeds, seed_key=seed_key, parameter_keys=keys,
                 runs=runs, analysis=analysis, source=source,
                 name=spec.get("name") or (os.path.splitext(os.path.basename(source))[0]
                                           if source else "sweep"))


# --------------------------------------------------------------------------------- one run
def _finite(x) -> float:
    x = float(x)
    return x if math.isfinite(x) else math.nan


def analyse_run(run_dir: str, band: float = 3.0, hold: float | None = 5.0,
                use_analyze: bool = True) -> dict:
    """The numbers a sweep records for one finished run (from thermo.csv and
    config.resolved.json): final T, c and t; the thermalization time from a2 (first instant
    after which |a2 − a2_N| < band × SE_N for ``hold`` collisions per particle; in collisions
    per particle and in time, NaN if not reached); for inelastic runs Haff's t0 ± err and T0;
    the mean compressibility factor and collision rate. If :mod:`edmd.analyze` exists, the
    scalar numbers of its ``analyze_directory`` are added (names not already used) unless
    ``use_analyze`` is false."""
    from .analysis.cooling import haff_fit
    from .analysis.thermalization import a2_criteria, thermalization_time
    from .io import config as _cfg
    from .runner import RESOLVED_FILE, THERMO_FILE

    with open(os.path.join(run_dir, RESOLVED_FILE), encoding="utf-8") as f:
        resolved = json.load(f)
    cfg = _cfg.config_from_resolved(resolved)
    n, dim = cfg.system.n, cfg.system.dim
    th = _thermo.read_columns(os.path.join(run_dir, THERMO_FILE))
    model = cfg.model.restitution_model()
    eps = getattr(model, "eps", None)
    out = {"n": n, "dim": dim,
           "packing_fraction": _finite(resolved["derived"]["packing_fraction"]),
           "eps": _finite(eps) if eps is not None else math.nan,
           "restitution_model": type(model).__name__}
    t, c, T = th["time"], th["collisions_per_particle"], th["temperature"]
    out.update(final_time=_finite(t[-1]), final_collisions_per_particle=_finite(c[-1]),
               final_temperature=_finite(T[-1]))
    with np.errstate(all="ignore"):
        out["mean_compressibility"] = _finite(np.nanmean(th["compressibility"][1:])) \
            if len(t) > 1 else math.nan
        out["mean_collision_rate"] = _finite(np.nanmean(th["collision_rate"][1:])) \
            if len(t) > 1 else math.nan
    # thermalization time from the a2 column (same criterion as analysis.thermalization)
    crit = a2_criteria(t, c, T, th["a2"], n, dim)
    tt = thermalization_time(crit, band=float(band), hold=None if hold is None else float(hold))
    out.update(thermalized=bool(tt.found), thermalization_collisions=_finite(tt.collisions_per_particle),
               thermalization_time=_finite(tt.time), a2_initial=_finite(th["a2"][0]))
    out.update(haff_t0=math.nan, haff_t0_err=math.nan, haff_T0=math.nan)
    if eps is not None and eps < 1 and len(t) >= 3 and np.all(np.isfinite(T)):
        try:
            fit = haff_fit(t, T)
            out.update(haff_t0=_finite(fit.t0), haff_t0_err=_finite(fit.t0_err),
                       haff_T0=_finite(fit.T0))
        except Exception as exc:  # noqa: BLE001 - a failed fit is a NaN, not a failed run
            out["haff_error"] = f"{type(exc).__name__}: {exc}"
    _an = None
    if use_analyze:
        try:
            from . import analyze as _an  # optional: the full per-run analysis
        except ImportError:
            _an = None
    if _an is not None and hasattr(_an, "analyze_directory"):
        try:
            extra = _flatten(_an.analyze_directory(run_dir))
            for k, v in extra.items():
                if k not in out and isinstance(v, (int, float, bool, np.number)):
                    out[k] = v.item() if isinstance(v, np.number) else v
        except Exception as exc:  # noqa: BLE001
            out["analyze_error"] = f"{type(exc).__name__}: {exc}"
    return out


def _checkpoint_complete(job_dir: str) -> bool:
    """Whether the checkpoint already reaches the run's target (the process was killed after
    the final checkpoint and before the marker)."""
    from .runner import CHECKPOINT_FILE, target_reached
    from .simulation import Simulation

    sim = Simulation.load(os.path.join(job_dir, CHECKPOINT_FILE))
    extra = sim.checkpoint_extra.get("runner") or {}
    return target_reached(sim, extra.get("target_collisions"), extra.get("target_time"))


def _write_json(path: str, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=True) + "\n")


def run_job(job_dir: str, config: dict, analysis: dict | None = None, attempt: int = 1,
            stop_file: str | None = None) -> dict:
    """Run (or resume, or just analyse) one sweep run in ``job_dir`` and write its marker.
    Executed on a Dask worker; never raises: returns the marker dict (status ``finished``,
    ``interrupted`` — the sweep was stopped: ``stop_file`` appeared, the run wrote its
    checkpoint — or ``failed`` with ``error``). A run whose ``stop_file`` exists before it
    starts is not started (status ``interrupted``, ``started`` false, no marker written)."""
    if stop_file and os.path.exists(stop_file):
        return {"status": "interrupted", "started": False}
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = "1"
    t_start = time.perf_counter()
    marker = {"status": "failed", "attempt": attempt, "pid": os.getpid(),
              "host": os.uname().nodename}
    analysis = analysis or {}
    from .io.config import ConfigError

    try:
        from .runner import CHECKPOINT_FILE, resume_directory, run_directory

        ck = os.path.join(job_dir, CHECKPOINT_FILE)
        resumed = os.path.exists(ck)
        wall = None
        if resumed and _checkpoint_complete(job_dir):
            res = None
        elif resumed:
            res = resume_directory(job_dir, quiet=True, stop_file=stop_file)
        else:
            res = run_directory(config, job_dir, quiet=True, overwrite=True, stop_file=stop_file)
        if res is not None and res.status != "finished" and stop_file \
                and os.path.exists(stop_file):
            marker.update(status="interrupted", signal=res.signal, collisions=res.collisions,
                          error=f"stopped by {res.signal} at {res.collisions} collisions; "
                                "it resumes from its checkpoint when the sweep is run again",
                          task_seconds=time.perf_counter() - t_start)
            _write_json(os.path.join(job_dir, DONE_FILE), marker)
            return marker
        if res is not None:
            if res.status != "finished":
                raise RuntimeError(f"the run was interrupted ({res.signal}); it resumes from "
                                   "its checkpoint on the next attempt")
            wall = res.wall_seconds
        else:
            with contextlib.suppress(Exception):
                from .simulation import Simulation
                sim = Simulation.load(ck)
                wall = float(sim.checkpoint_extra["runner"].get("wall_seconds", math.nan))
        results = analyse_run(job_dir, analysis.get("band", 3.0), analysis.get("hold", 5.0),
                              bool(analysis.get("analyze", True)))
        marker.update(status="finished", resumed=resumed, wall_seconds=wall, results=results)
    except Exception as exc:  # noqa: BLE001 - recorded, retried by the parent
        marker.update(error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(),
                      deterministic=isinstance(exc, ConfigError))
    marker["task_seconds"] = time.perf_counter() - t_start
    marker["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    with contextlib.suppress(OSError):
        _write_json(os.path.join(job_dir, DONE_FILE), marker)
    return marker


# --------------------------------------------------------------------------------- the sweep
@dataclasses.dataclass
class SweepResult:
    """What :func:`run_sweep` did and where its tables are.

    ``rows`` holds one dict per run (the ``results`` table); ``ran`` the ids executed by this
    call (empty when everything was already finished); ``failures`` maps id → error message
    of the runs that failed; ``interrupted`` names the signal that stopped the sweep (its
    unfinished runs are ``"interrupted"`` or ``"pending"`` and continue on the next call).
    """

    out_dir: str
    n_runs: int
    n_finished: int
    n_failed: int
    ran: list
    skipped: list
    failures: dict
    rows: list
    summary: list
    files: dict
    wall_seconds: float
    dashboard: str | None = None
    interrupted: str | None = None  # the signal that stopped the sweep (SIGINT, SIGTERM)

    @property
    def ok(self) -> bool:
        return self.n_failed == 0 and self.n_finished == self.n_runs and not self.interrupted

    def table(self):
        """The results as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.rows)


def _read_marker(job_dir: str) -> dict | None:
    try:
        with open(os.path.join(job_dir, DONE_FILE), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _init_workspace(out_dir: str, sweep: Sweep) -> str:
    ws = os.path.join(out_dir, "workspace")
    os.makedirs(ws, exist_ok=True)
    sig = os.path.join(out_dir, ".signac")
    os.makedirs(sig, exist_ok=True)
    if not os.path.exists(os.path.join(sig, "config")):
        with open(os.path.join(sig, "config"), "w") as f:
            f.write("schema_version = 2\n")
    path = os.path.join(out_dir, SWEEP_FILE)
    new = sweep.to_dict()
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            old = json.load(f)
        if json.dumps(old.get("base"), sort_keys=True) != json.dumps(new["base"], sort_keys=True):
            raise SweepError(
                f"{out_dir} holds a sweep with a different base config; its finished runs "
                "would not match. Use another --out directory (or remove this one)")
        known = {r["id"]: r for r in old.get("runs", [])}
        known.update({r["id"]: r for r in new["runs"]})   # extending a sweep keeps old runs
        new["runs"] = list(known.values())
    _write_json(path, new)
    for r in sweep.runs:
        d = os.path.join(ws, r.id)
        os.makedirs(d, exist_ok=True)
        sp = os.path.join(d, STATEPOINT_FILE)
        if not os.path.exists(sp):
            atomic_write_text(sp, json.dumps(r.statepoint))
    return ws


def _warm_numba(runs: list) -> None:
    """Compile (or load from the on-disk cache) the engine once in this process, for every
    dimension and collision model of the sweep, so that workers start from a warm cache.
    Returns the name of a signal that stopped it (then the sweep stops), else None."""
    from .runner import run_directory

    seen = set()
    for r in runs:
        sysc, model = r.config.get("system", {}), r.config.get("model", {})
        key = (sysc.get("dim", 2), json.dumps(model.get("restitution", 1.0), sort_keys=True))
        if key in seen:
            continue
        seen.add(key)
        cfg = {"system": {"n": 64, "dim": key[0], "packing_fraction": 0.1, "seed": 1},
               "run": {"collisions": 200},
               "record": {"thermo_every": 1.0, "snapshot_every": 0.0}}
        if "restitution" in model:
            cfg["model"] = {"restitution": model["restitution"]}
        with tempfile.TemporaryDirectory(prefix="edmd-warm-") as d:
            with contextlib.suppress(Exception):
                res = run_directory(cfg, d, quiet=True)
                if res.status == "interrupted":
                    return res.signal
    return None


class _SweepStop:
    """SIGINT / SIGTERM during a sweep, handled as ``edmd run`` handles them.

    The first signal starts no new run and asks the running ones to stop: the stop file
    (``out_dir/.edmd-stop-<token>``, on the file system the workers share) is written with the
    signal's name, every run checks for it after each chunk, writes its checkpoint and logs,
    releases its directory lock and returns ``"interrupted"``; the sweep then writes its
    tables and returns. A second SIGINT stops at once (KeyboardInterrupt; the runs' last
    checkpoints stay valid). The handlers are installed whatever the inherited disposition:
    a sweep started in the background of a script inherits SIGINT *ignored* and would
    otherwise never stop on ``kill -INT``. The workers of the embedded cluster ignore SIGINT
    (:func:`_client`), so a Ctrl-C, which the terminal sends to the whole process group, does
    not kill them with a traceback in the middle of a run.
    """

    def __init__(self, out_dir: str, say):
        import uuid

        self.path = os.path.join(out_dir, f".edmd-stop-{uuid.uuid4().hex[:12]}")
        self.signal: str | None = None
        self._say = say
        self._old: dict = {}

    def _handler(self, signum, frame):
        import signal

        name = signal.Signals(signum).name
        if self.signal is not None:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            return
        self.request(name)
        self._say(f"edmd sweep: {name} received: stopping the running runs after their current "
                  "chunk (they write their checkpoints); Ctrl-C again to stop at once")

    def request(self, name: str) -> None:
        self.signal = name
        with contextlib.suppress(OSError):
            atomic_write_text(self.path, name)

    def __enter__(self):
        import signal
        import threading

        for old in _stale_stop_files(os.path.dirname(self.path)):
            with contextlib.suppress(OSError):
                os.unlink(old)
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        import signal

        for sig, h in self._old.items():
            signal.signal(sig, h)
        self._old.clear()
        with contextlib.suppress(OSError):
            os.unlink(self.path)


def _stale_stop_files(out_dir: str) -> list[str]:
    with contextlib.suppress(OSError):
        return [os.path.join(out_dir, f) for f in os.listdir(out_dir)
                if f.startswith(".edmd-stop-")]
    return []


try:  # sweeps need distributed (the "sweep" extra); the rest of this module does not
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover
    _WorkerPlugin = object


class _IgnoreSigint(_WorkerPlugin):
    """A Dask worker plugin: the worker process ignores SIGINT (a terminal's Ctrl-C reaches
    the whole process group; the sweep stops the runs itself, through the stop file)."""

    name = "edmd-ignore-sigint"

    def setup(self, worker=None):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _client(workers, scheduler, n_todo):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("sweeps run on Dask: pip install 'edmd[sweep]' "
                         "(dask[distributed], pyarrow, bokeh)") from None

    if scheduler is not None:
        if isinstance(scheduler, Client):
            yield scheduler
            return
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    import logging
    import signal
    import threading

    n = workers or min(os.cpu_count() or 1, max(n_todo, 1))
    old = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"    # inherited by the nanny and worker processes
    # the worker processes start with SIGINT ignored (an ignored signal stays ignored across
    # exec, so they never see a Ctrl-C); a SIGINT in these seconds is lost, SIGTERM is not
    old_int = None
    if threading.current_thread() is threading.main_thread():
        old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               env={"NUMBA_NUM_THREADS": "1"}, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    finally:
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        if old is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = old
    client = Client(cluster)
    try:
        with contextlib.suppress(Exception):  # also for workers the nanny restarts
            client.register_plugin(_IgnoreSigint())
        yield client
    finally:
        client.close()
        cluster.close()


def run_sweep(sweep_file_or_dict, out_dir, workers: int | None = None, scheduler=None,
              retries: int = 2, progress: bool = True, log=None) -> SweepResult:
    """Run every run of a sweep on Dask and aggregate the results.

    ``sweep_file_or_dict``: a sweep TOML path or the same as a dict (see the module docstring).
    ``out_dir``: the workspace (created; re-running continues it). ``workers``: processes of the
    embedded ``LocalCluster`` (one thread each; default: the CPU count, at most the runs to
    do). ``scheduler``: an existing cluster instead — a scheduler address (``tcp://...``), or a
    ``dask.distributed.Client`` (e.g. of a dask-jobqueue ``SLURMCluster``). ``retries``: how
    many times a failed run (an exception, or its worker died) is retried. ``progress``: a tqdm
    bar over the runs and the dashboard address on stderr.

    Returns a :class:`SweepResult`; writes results/summary tables (Parquet and CSV) into
    ``out_dir``. Raises :class:`SweepError` for a malformed sweep file; a run's failure is
    recorded in its row (``status = "failed"``, ``error``), never raised.
    """
    from .io.config import ConfigError, validate_data

    t0 = time.perf_counter()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    say = log if progress else (lambda msg: None)
    sweep = load_sweep(sweep_file_or_dict)
    out_dir = os.path.abspath(os.fspath(out_dir))
    ws = _init_workspace(out_dir, sweep)

    todo, skipped, failures = [], [], {}
    attempts: dict[str, int] = {}
    for r in sweep.runs:
        m = _read_marker(os.path.join(ws, r.id))
        if m and m.get("status") == "finished":
            skipped.append(r.id)
            continue
        try:
            validate_data(copy.deepcopy(r.config), source=f"run {r.id}")
        except ConfigError as exc:
            marker = {"status": "failed", "attempt": 1, "error": f"ConfigError: {exc}",
                      "deterministic": True}
            _write_json(os.path.join(ws, r.id, DONE_FILE), marker)
            failures[r.id] = marker["error"]
            continue
        todo.append(r)
    ran, dashboard = [], None
    say(f"edmd sweep: {len(sweep.runs)} runs, {len(skipped)} finished before, "
        f"{len(failures)} invalid, {len(todo)} to run -> {out_dir}")
    with _SweepStop(out_dir, log) as stop:
        if todo:
            sig = _warm_numba(todo)
            if sig is not None:
                stop.request(sig)
            else:
                dashboard = _execute(sweep, todo, ws, workers, scheduler, retries, progress,
                                     say, failures, attempts, ran, stop)
        rows = collect_rows(out_dir, sweep)
        summary = summarize(rows, sweep.parameter_keys)
        files = write_tables(out_dir, rows, summary)
    n_fin = sum(r["status"] == "finished" for r in rows)
    unfinished = ("failed",) if stop.signal else None
    failures = {r["id"]: r.get("error", "") for r in rows if r["status"] != "finished"
                and (unfinished is None or r["status"] in unfinished)}
    res = SweepResult(out_dir=out_dir, n_runs=len(rows), n_finished=n_fin,
                      n_failed=len(failures), ran=ran, skipped=skipped, failures=failures,
                      rows=rows, summary=summary, files=files,
                      wall_seconds=time.perf_counter() - t0, dashboard=dashboard,
                      interrupted=stop.signal)
    say(f"edmd sweep: {n_fin}/{len(rows)} finished, {len(failures)} failed, "
        f"{res.wall_seconds:.1f} s; table {files['results_parquet']}")
    for jid, msg in failures.items():
        say(f"  failed {jid}: {msg.splitlines()[0] if msg else ''}")
    if stop.signal:
        left = len(rows) - n_fin - len(failures)
        log(f"edmd sweep: stopped by {stop.signal}; {left} run(s) not finished keep their "
            "checkpoints: run the same command again to continue")
    return res


def _execute(sweep, todo, ws, workers, scheduler, retries, progress, say, failures, attempts,
             ran, stop):
    from dask.distributed import as_completed

    by_id = {r.id: r for r in todo}
    with _client(workers, scheduler, len(todo)) as client:
        dashboard = getattr(client, "dashboard_link", None)
        try:
            import bokeh  # noqa: F401
            have_dash = True
        except ImportError:
            have_dash = False
        if dashboard:
            say(f"Dask dashboard: {dashboard}" + ("" if have_dash else
                "  (install bokeh to serve it: pip install 'bokeh>=3.1')"))
        nthreads = max(1, sum(client.nthreads().values()))

        def submit(r):
            attempts[r.id] = attempts.get(r.id, 0) + 1
            return client.submit(run_job, os.path.join(ws, r.id), r.config, sweep.analysis,
                                 attempts[r.id], stop.path,
                                 key=f"edmd-run-{r.id}-{attempts[r.id]}", pure=False, retries=0)

        if stop.signal is not None:  # stopped while the cluster started
            return dashboard
        futures = {submit(r): r.id for r in todo}
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(todo), unit="run", desc="sweep", file=sys.stderr)
        done = failed = 0
        ac = as_completed(list(futures))
        for fut in ac:
            jid = futures.pop(fut)
            try:
                marker = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the worker died
                marker = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                          "deterministic": False}
                with contextlib.suppress(OSError):
                    _write_json(os.path.join(ws, jid, DONE_FILE),
                                marker | {"attempt": attempts.get(jid, 1)})
            if marker.get("status") == "interrupted":
                if marker.get("started", True):
                    ran.append(jid)
            elif marker.get("status") == "finished":
                done += 1
                ran.append(jid)
                failures.pop(jid, None)
                if bar is not None:
                    bar.update(1)
            elif (not marker.get("deterministic") and attempts.get(jid, 1) <= retries
                  and stop.signal is None):
                say(f"run {jid} failed (attempt {attempts[jid]}): "
                    f"{marker.get('error', '').splitlines()[0] if marker.get('error') else ''}; "
                    "retrying")
                nf = submit(by_id[jid])
                futures[nf] = jid
                ac.add(nf)
            else:
                failed += 1
                ran.append(jid)
                failures[jid] = marker.get("error", "")
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.set_postfix(done=done, running=min(len(futures), nthreads), failed=failed,
                                refresh=True)
        if bar is not None:
            bar.close()
    return dashboard


# --------------------------------------------------------------------------------- aggregation
def collect_rows(out_dir: str, sweep: Sweep | None = None) -> list[dict]:
    """A row per run of the workspace (from sweep.json and the markers)."""
    out_dir = os.fspath(out_dir)
    with open(os.path.join(out_dir, SWEEP_FILE), encoding="utf-8") as f:
        info = json.load(f)
    seed_key = info.get("seed_key", "system.seed")
    pkeys = info.get("parameter_keys", [])
    rows = []
    for r in info["runs"]:
        flat = _flatten({k: v for k, v in r["statepoint"].items() if k != "replica"})
        row = {"id": r["id"]}
        for k in pkeys:
            row[k] = flat.get(k)
        row["seed"] = flat.get(seed_key)
        row["replica"] = r["statepoint"].get("replica")
        m = _read_marker(os.path.join(out_dir, "workspace", r["id"])) or {"status": "pending"}
        row["status"] = m.get("status", "pending")
        row["attempts"] = m.get("attempt")
        row["wall_seconds"] = m.get("wall_seconds")
        row["error"] = m.get("error", "")
        for k, v in (m.get("results") or {}).items():
            row[k] = v
        rows.append(row)
    rows.sort(key=lambda x: (json.dumps([x.get(k) for k in pkeys]), x["replica"] or 0))
    return rows


_NOT_RESULTS = {"id", "seed", "replica", "status", "attempts", "error", "n", "dim"}


def _mean_err(vals):
    """(mean, SE, n) over the runs of a parameter point: the numbers among ``vals`` (a missing
    or non-numeric entry is no result) through :func:`edmd.analysis.result.mean_over_seeds`."""
    numbers = [v for v in vals if isinstance(v, (int, float)) and not isinstance(v, bool)]
    m = mean_over_seeds(numbers)
    return m.mean, m.standard_error, m.n


def summarize(rows: list[dict], parameter_keys: list) -> list[dict]:
    """A row per parameter point: n_runs, n_finished and mean/err/n of every numeric result
    over the finished seeds (err = sample standard deviation / √n, NaN for n < 2)."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(json.dumps([r.get(k) for k in parameter_keys]), []).append(r)
    numeric = []
    for r in rows:
        for k, v in r.items():
            if (k not in _NOT_RESULTS and k not in parameter_keys and k not in numeric
                    and isinstance(v, (int, float)) and not isinstance(v, bool)):
                numeric.append(k)
    out = []
    for rs in groups.values():
        fin = [r for r in rs if r["status"] == "finished"]
        s = {k: rs[0].get(k) for k in parameter_keys}
        s.update(n_runs=len(rs), n_finished=len(fin), n_failed=len(rs) - len(fin))
        if any("thermalized" in r for r in fin):
            s["n_thermalized"] = sum(bool(r.get("thermalized")) for r in fin)
        for k in numeric:
            m, e, n = _mean_err([r.get(k) for r in fin])
            s[f"{k}_mean"], s[f"{k}_err"], s[f"{k}_n"] = m, e, n
        out.append(s)
    return out


def _columns(rows):
    cols = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def _arrow_table(rows):
    import pyarrow as pa

    cols = _columns(rows)
    arrays = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {int, float} and float in kinds:
            vals = [None if v is None else float(v) for v in vals]
        elif len(kinds) > 1:
            vals = [None if v is None else (v if isinstance(v, str) else json.dumps(v))
                    for v in vals]
        arrays[c] = pa.array(vals)
    return pa.table(arrays)


def write_tables(out_dir: str, rows: list[dict], summary: list[dict]) -> dict:
    """Write results.{parquet,csv} and summary.{parquet,csv}; return their paths."""
    import pyarrow.parquet as pq

    files = {}
    for name, data in ((RESULTS, rows), (SUMMARY, summary)):
        pth = os.path.join(out_dir, f"{name}.parquet")
        with atomic_file(pth, "wb") as f:
            pq.write_table(_arrow_table(data), f)
        files[f"{name}_parquet"] = pth
        cpath = os.path.join(out_dir, f"{name}.csv")
        cols = _columns(data)
        with atomic_file(cpath, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for r in data:
                w.writerow(["" if r.get(c) is None else
                            (repr(r[c]) if isinstance(r.get(c), float) else r[c]) for c in cols])
        files[f"{name}_csv"] = cpath
    return files


# --------------------------------------------------------------------------------- report
def _read_parquet_rows(path):
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def _nan(v):
    return math.nan if v is None else float(v)


def _plot_vs(ax, summary, varied, xkey_param, xcol, ycol, label_y):
    """Error-bar series of summary[ycol] against summary[xcol]; one series per combination of
    the other varied parameters."""
    others = [k for k in varied if k != xkey_param]
    series: dict = {}
    for s in summary:
        series.setdefault(tuple(s.get(k) for k in others), []).append(s)
    drawn = False
    for key, ss in sorted(series.items(), key=lambda kv: json.dumps(kv[0])):
        ss = sorted(ss, key=lambda s: _nan(s.get(f"{xcol}_mean")))
        x = [_nan(s.get(f"{xcol}_mean")) for s in ss]
        y = [_nan(s.get(f"{ycol}_mean")) for s in ss]
        e = [_nan(s.get(f"{ycol}_err")) for s in ss]
        if not any(math.isfinite(v) for v in y):
            continue
        e = [0.0 if not math.isfinite(v) else v for v in e]
        lab = ", ".join(f"{k.split('.')[-1]} = {v}" for k, v in zip(others, key)) or None
        ax.errorbar(x, y, e, fmt="o-", capsize=3, label=lab)
        drawn = True
    ax.set_ylabel(label_y)
    if drawn and others:
        ax.legend(fontsize=7)
    return drawn


def sweep_report(out_dir) -> dict:
    """Figures and an HTML report of a sweep's tables: thermalization time against packing
    fraction and/or Haff's t0 against ε (with mean ± SE over seeds), whichever the sweep
    varies, else the final temperature against the first varied parameter. Writes
    ``out_dir/figures/*.png`` and ``out_dir/report.html`` (:func:`edmd.report.write_report`);
    the tables are rebuilt from the workspace first. Returns {"report", "figures", ...}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .report import Section, write_report

    out_dir = os.path.abspath(os.fspath(out_dir))
    if not os.path.exists(os.path.join(out_dir, SWEEP_FILE)):
        raise SweepError(f"{out_dir} holds no sweep (no {SWEEP_FILE}); run `edmd sweep` first")
    with open(os.path.join(out_dir, SWEEP_FILE), encoding="utf-8") as f:
        info = json.load(f)
    pkeys = info.get("parameter_keys", [])
    rows = collect_rows(out_dir)
    summary = summarize(rows, pkeys)
    write_tables(out_dir, rows, summary)
    varied = [k for k in pkeys if len({json.dumps(r.get(k)) for r in rows}) > 1]
    figdir = os.path.join(out_dir, "figures")
    os.makedirs(figdir, exist_ok=True)
    figures = []

    def vary(col):
        vals = {round(_nan(s.get(f"{col}_mean")), 9) for s in summary
                if math.isfinite(_nan(s.get(f"{col}_mean")))}
        return len(vals) > 1

    eta_param = next((k for k in varied if k.endswith(("packing_fraction", "box", ".n"))), None)
    eps_param = next((k for k in varied if "restitution" in k), None)
    if vary("packing_fraction") and any(math.isfinite(_nan(s.get("thermalization_collisions_mean")))
                                        for s in summary):
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        _plot_vs(axes[0], summary, varied, eta_param, "packing_fraction",
                 "thermalization_collisions", "thermalization time (collisions per particle)")
        _plot_vs(axes[1], summary, varied, eta_param, "packing_fraction",
                 "thermalization_time", "thermalization time (time units)")
        for ax in axes:
            ax.set_xlabel("packing fraction η")
            ax.set_ylim(bottom=0)
        n = {r.get("n") for r in rows if r.get("n")}
        fig.suptitle(f"thermalization time against packing fraction (mean ± SE over "
                     f"{info.get('seeds')} seeds, N = {', '.join(map(str, sorted(n)))})",
                     fontsize=9)
        p = os.path.join(figdir, "thermalization_vs_packing_fraction.png")
        fig.savefig(p, dpi=120)
        plt.close(fig)
        figures.append(p)
    if vary("eps") and any(math.isfinite(_nan(s.get("haff_t0_mean"))) for s in summary):
        fig, ax = plt.subplots(figsize=(5.5, 3.8), constrained_layout=True)
        _plot_vs(ax, summary, varied, eps_param, "eps", "haff_t0", "Haff t0 (time units)")
        ax.set_xlabel("coefficient of restitution ε")
        ax.set_yscale("log")
        ax.set_title("Haff's t0 against ε (mean ± SE over seeds)", fontsize=9)
        p = os.path.join(figdir, "haff_t0_vs_eps.png")
        fig.savefig(p, dpi=120)
        plt.close(fig)
        figures.append(p)
    if not figures and varied:
        xk = varied[0]
        fig, ax = plt.subplots(figsize=(5.5, 3.8), constrained_layout=True)
        xs = sorted({r.get(xk) for r in rows if isinstance(r.get(xk), (int, float))})
        if xs:
            ss = {s.get(xk): s for s in summary}
            ax.errorbar(xs, [_nan(ss[x].get("final_temperature_mean")) for x in xs],
                        [_nan(ss[x].get("final_temperature_err")) for x in xs], fmt="o-",
                        capsize=3)
            ax.set_xlabel(xk)
            ax.set_ylabel("final temperature")
            p = os.path.join(figdir, "final_temperature.png")
            fig.savefig(p, dpi=120)
            figures.append(p)
        plt.close(fig)

    show = [c for c in ("n_finished", "n_failed", "thermalization_collisions_mean",
                        "thermalization_collisions_err", "thermalization_time_mean",
                        "thermalization_time_err", "haff_t0_mean", "haff_t0_err",
                        "final_temperature_mean") if any(c in s for s in summary)]
    sections = [Section("Summary over seeds",
                        [f"{len(rows)} runs, {sum(r['status'] == 'finished' for r in rows)} "
                         f"finished; varied: {', '.join(varied) or 'nothing (seeds only)'}. "
                         "mean ± standard error over the seeds."],
                        figures=figures,
                        table={"columns": pkeys + show,
                               "rows": [[s.get(k) for k in pkeys + show] for s in summary]})]
    bad = [r for r in rows if r["status"] != "finished"]
    if bad:
        sections.append(Section("Failed or pending runs", table={
            "columns": ["id"] + pkeys + ["seed", "status", "error"],
            "rows": [[r["id"]] + [r.get(k) for k in pkeys] +
                     [r.get("seed"), r["status"], (r.get("error") or "")[:300]] for r in bad]}))
    report = write_report(os.path.join(out_dir, "report.html"),
                          f"edmd sweep: {info.get('name', 'sweep')}", sections,
                          intro=f"workspace {out_dir}")
    return {"report": report, "figures": figures, "varied": varied, "n_runs": len(rows),
            "n_failed": len(bad)}
