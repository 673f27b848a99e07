"""What engine state read from a file must mean before any kernel sees it, and the memory a
system needs (:func:`require_memory`).

The kernels do no bounds checks (they would cost the loop its speed): an index out of range in
a checkpoint is a read or write anywhere in memory, a list that runs in a circle is a hang. A
checkpoint is input from a file, so :func:`check_state` checks the meaning of every array of
:data:`edmd.engine.state.FIELDS` once, when it is loaded (after the shape and dtype check of
:func:`edmd.engine.state.check_arrays`), in O(N) NumPy passes plus one compiled walk of the
linked lists (:func:`_walk`; no vectorised pass follows a list in O(N)).

The invariants, by group (see the modules named):

* Scalars: every ``fs`` entry finite, scale, mass and dmin > 0, t_now >= 0; every ``ist``
  counter >= 0, the pair that stopped a collapse a particle index.
* Grid (:mod:`~edmd.engine.cells`): positive finite box, ncell >= 3 per axis with
  ncell × cellw == box and cellw >= the largest diameter; ``cellc`` in the grid; ``head``,
  ``nxt``, ``prv`` lists that hold each particle once, in the cell ``cellc`` names, with ``prv``
  the inverse of ``nxt``; each particle's position (at its clock) within the crossing skin
  (:func:`~edmd.engine.cells.cell_skin`) of that cell.
* Particles (:mod:`~edmd.engine.layout`): finite positions and velocities, clocks <= t_now,
  positive diameters and masses (fs mass and dmin their sum and minimum), collision counts >= 0
  summing to twice the collisions, last-collision times <= the true time, ``order`` a
  permutation.
* Events (:mod:`~edmd.engine.predict`): a partner is another particle, a wall code −1 − w with
  w < 2 d, or NO_EVENT (whose time must be infinite: the loop never processes it); stamps >= −1
  and never above the partner's collision count; candidate collisions (``cand``) with another
  particle, none or unknown, at a time that is not NaN, their stamps (of the events that are
  not collisions) never above the candidate partner's count.
* Calendar (:mod:`~edmd.engine.queue`): a header with heap size m in [0, N], finite origin,
  positive width and cursor in range; heap rows 0..m−1 a heap (by time) of distinct particles
  with ``hpos[:, 0]`` its inverse; every other particle once in the list of the bucket
  ``hpos[:, 0]`` names (``qhead`` and ``hpos[:, 1:]``, previous links the inverse of the next
  ones), no bucket below the cursor; no event time NaN or before now.
* Model: finite parameters; spins (rows only for a rough kind) finite, ω_z only in 2D.
* Walls (:mod:`~edmd.engine.walls`): known kinds, both ends of an axis walled or neither, the
  parameters each kind allows, finite sums (the momentum taken up >= 0), hits >= 0; every
  particle's centre at least its radius inside a wall (a moving one where it is now); the
  collision counts then sum to twice the collisions plus the wall hits (a hit renews the
  particle's stamp) plus the particles kicked (two per white-noise kick, one per Andersen
  redraw); a re-check code only with a moving wall or Lees–Edwards shear.
* Gravity (:mod:`~edmd.engine.gravity`): finite, along walled axes only, velocity scale 1;
  positions are checked in the lab (records are in the falling frame).
* Drive (:mod:`~edmd.engine.drive`): without kick clocks, zero parameters and kicks; with them,
  positive strength and rate, clocks not before now, ``engine_of`` the inverse of ``order``.

A tolerance of round-off size applies where the engine itself rounds (clocks against now, a
position against its cell's skin, ncell × cellw against the box).
"""

from __future__ import annotations

import contextlib
import contextvars
import os

import numpy as np
from numba import njit

from ..errors import InvalidParameterError
from .cells import cell_skin
from .collide import ROUGH_CONSTANT, ROUGH_SMOOTH, ROUGH_WALTON
from .events import KICK_CODE, NO_EVENT, REBUILD_CODE, RECHECK_CODE, WALL_CODE
from .layout import INDEX, D, T, V, X
from .queue import ID, KEY, QOFF
from .state import (
    BAD_I,
    BAD_J,
    BASE,
    COLLISIONS,
    COUNTS,
    DMIN,
    FIELDS,
    MASS,
    REALS,
    SCALE,
    T_NOW,
    TRUE_NOW,
    shape_of,
    sizes,
)
from .walls import KIND_SINUSOIDAL, SINE_MIN_STEP

#: relative round-off allowed where the engine rounds (clocks, positions in their cells)
_ROUND = 1e-9

_FIX = (
    "; the checkpoint is damaged or was edited and cannot be continued: use an intact copy "
    "or start the run again"
)


@njit(cache=True)
def _walk(first, nxt, label):
    """Give every member of the linked list that starts at ``first[c]`` (then ``nxt[j]`` until
    −1) the label c, for every c. Returns −1, or the first member reached a second time (a list
    that joins another one or runs in a circle). Every index must lie in [−1, len(nxt))."""
    label[:] = -1
    for c in range(first.shape[0]):
        j = first[c]
        while j >= 0:
            if label[j] >= 0:
                return j
            label[j] = c
            j = nxt[j]
    return -1


def _at(mask) -> int:
    """The first index where the 1-D ``mask`` is True."""
    return int(np.argmax(mask))


def _range(name, x, lo, hi, what="") -> str | None:
    """A message if an entry of the integer array ``x`` lies outside [lo, hi) (bounds per
    column for a 2-D ``x`` may be arrays)."""
    if x.size == 0:
        return None
    if x.ndim == 1:
        if x.min() >= lo and x.max() < hi:
            return None
    else:
        # column by column: a reduction along axis 0 of a C-ordered array is ten times slower
        los, his = np.broadcast_to(lo, x.shape[1:]), np.broadcast_to(hi, x.shape[1:])
        if all(x[:, k].min() >= los[k] and x[:, k].max() < his[k] for k in range(x.shape[1])):
            return None
    bad = (x < lo) | (x >= hi)
    where = np.unravel_index(int(np.argmax(bad)), x.shape)
    lo_w = np.broadcast_to(lo, x.shape)[where]
    hi_w = np.broadcast_to(hi, x.shape)[where]
    idx = ", ".join(str(int(w)) for w in where)
    return f"array {name!r}[{idx}] = {x[where]} is outside [{lo_w}, {hi_w}){what}"


def _finite_columns(name, x, cols, what) -> str | None:
    """A message if an entry in the columns ``cols`` of the 2-D float array ``x`` is not
    finite (``what[c]`` says what column c holds)."""
    if np.isfinite(x).all():
        return None  # the common case in one pass over the whole array
    for c in cols:
        ok = np.isfinite(x[:, c])
        if not ok.all():
            i = _at(~ok)
            return f"array {name!r}[{i}, {c}] = {x[i, c]} ({what[c]}) is not finite"
    return None


def _finite(name, x, what="") -> str | None:
    ok = np.isfinite(x)
    if ok.all():
        return None
    i = _at(~ok)
    return f"array {name!r}[{i}] = {x[i]} is not finite{what}"


def _integral(x) -> bool:
    return bool(np.isfinite(x) and x == np.floor(x))


def _scalars(a, n, dim):
    fs, ist = a["fs"], a["ist"]
    for k, name in enumerate(REALS):
        if not np.isfinite(fs[k]):
            return f"array 'fs' entry {name} = {fs[k]} is not finite"
    for k, name in ((SCALE, "scale"), (MASS, "mass"), (DMIN, "dmin")):
        if not fs[k] > 0:
            return f"array 'fs' entry {name} = {fs[k]} is not positive"
    for k in (T_NOW, BASE, TRUE_NOW):
        if fs[k] < 0:
            return f"array 'fs' entry {REALS[k]} = {fs[k]} is negative (times start at 0)"
    for k, name in enumerate(COUNTS):
        if ist[k] < 0:
            return f"array 'ist' counter {name} = {ist[k]} is negative"
    for k in (BAD_I, BAD_J):
        if ist[k] >= n:
            return f"array 'ist' entry {COUNTS[k]} = {ist[k]} is not a particle index (< {n})"
    return None


def _grid(a, n, dim):
    box, ncell, cellw = a["box"], a["ncell"], a["cellw"]
    p = _finite("box", box) or _finite("cellw", cellw)
    if p:
        return p
    if np.any(box <= 0) or np.any(cellw <= 0):
        return f"box {box.tolist()} and cell widths {cellw.tolist()} must be positive"
    if np.any(ncell < 3):
        return f"array 'ncell' = {ncell.tolist()}: the grid needs at least 3 cells per axis"
    cells = 1
    for c in ncell.tolist():
        cells *= c  # Python integers: a product that overflows int64 cannot pass for small
    if cells != a["head"].shape[0] or cells >= np.iinfo(INDEX).max:
        return (
            f"array 'ncell' = {ncell.tolist()} makes {cells} cells, but 'head' has "
            f"{a['head'].shape[0]} entries"
        )
    if np.any(np.abs(ncell * cellw - box) > 1e-12 * box):
        return (
            f"arrays 'ncell' {ncell.tolist()} x 'cellw' {cellw.tolist()} do not make the box "
            f"{box.tolist()}"
        )
    return None


def _kicked(a) -> int:
    """Particles kicked so far: two per white-noise kick, one per Andersen redraw."""
    return int(a["kicks"][0]) * (2 if a["kick_params"][0] == 1.0 else 1)


def _particles(a, n, dim):
    P, fs = a["P"], a["fs"]
    what = {X + k: f"position {k}" for k in range(dim)}
    what.update({V + k: f"velocity {k}" for k in range(dim)})
    what.update({T: "clock", D: "diameter"})
    p = _finite_columns("P", P, sorted(what), what) or _finite("mass", a["mass"])
    if p:
        return p
    now = fs[T_NOW]
    late = P[:, T] > now + _ROUND * (1.0 + abs(now))
    if late.any():
        i = _at(late)
        return f"particle {i}'s clock P[{i}, {T}] = {P[i, T]} is later than the engine time {now}"
    diam, mass = P[:, D], a["mass"]
    dmin, dmax = diam.min(), diam.max()
    if dmin <= 0:
        i = _at(diam <= 0)
        return f"particle {i}'s diameter P[{i}, {D}] = {diam[i]} is not positive"
    if mass.min() <= 0:
        i = _at(mass <= 0)
        return f"array 'mass'[{i}] = {mass[i]} is not positive"
    if dmin != fs[DMIN]:
        return f"array 'fs' entry dmin = {fs[DMIN]} is not the smallest diameter {dmin}"
    total = mass.sum()
    if not (np.isfinite(total) and abs(total - fs[MASS]) <= 1e-9 * total):
        return f"array 'fs' entry mass = {fs[MASS]} is not the total mass {total}"
    cellw = a["cellw"]
    if np.any(cellw < dmax * (1.0 - _ROUND)):
        return (
            f"cell widths {cellw.tolist()} are narrower than the largest diameter "
            f"{dmax}: contacts would be missed"
        )
    ncoll, collisions = a["ncoll"], int(a["ist"][COLLISIONS])
    most = collisions + int(a["wall_hits"].sum()) + _kicked(a)
    if ncoll.min() < 0 or ncoll.max() > most:
        i = _at((ncoll < 0) | (ncoll > most))
        return (
            f"array 'ncoll'[{i}] = {ncoll[i]} is outside [0, {most}] (the collisions, "
            "wall hits and kicks in 'ist', 'wall_hits' and 'kicks')"
        )
    # the float sum catches an int64 sum that wrapped around; wall hits and kicks count too
    hits = int(a["wall_hits"].sum()) + _kicked(a)
    expected = 2 * collisions + hits
    if int(ncoll.sum()) != expected or abs(ncoll.sum(dtype=np.float64) - float(expected)) > 1e-6 * (
        1 + expected
    ):
        return (
            f"the particles' collision counts ('ncoll') sum to {ncoll.sum()}, not twice the "
            f"{collisions} collisions in 'ist' plus the wall hits and the particles kicked "
            f"({hits})"
        )
    tlast = a["tlast"]
    wrong = ~((tlast <= fs[TRUE_NOW]) & ((tlast >= 0) | (tlast == -np.inf)))
    if wrong.any():
        i = _at(wrong)
        return (
            f"array 'tlast'[{i}] = {tlast[i]}: a last collision must lie between time 0 and "
            f"the true time {fs[TRUE_NOW]} (or be -inf: none)"
        )
    burst = a["burst"]
    wrong = (burst < 0) | (burst > ncoll)
    if wrong.any():
        i = _at(wrong)
        return (
            f"array 'burst'[{i}] = {burst[i]} is outside [0, {ncoll[i]}] (the particle's "
            "collisions)"
        )
    order = a["order"]
    p = _range("order", order, 0, n)
    if p:
        return p
    seen = np.zeros(n, bool)
    seen[order] = True
    if not seen.all():
        return (
            f"array 'order' is not a permutation of 0..{n - 1}: user particle "
            f"{_at(~seen)} is missing"
        )
    return None


def _cells(a, n, dim):
    ncell, cellw, cellc = a["ncell"], a["cellw"], a["cellc"]
    head, nxt, prv = a["head"], a["nxt"], a["prv"]
    p = (
        _range("cellc", cellc, 0, ncell, " (the grid's cells on that axis)")
        or _range("head", head, -1, n)
        or _range("nxt", nxt, -1, n)
        or _range("prv", prv, -1, n)
    )
    if p:
        return p
    label = np.empty(n, np.int64)
    twice = _walk(np.ascontiguousarray(head), np.ascontiguousarray(nxt), label)
    if twice >= 0:
        return (
            f"cell lists ('head', 'nxt'): particle {twice} is reached twice (a list joins "
            "another or runs in a circle)"
        )
    if label.min() < 0:
        return f"cell lists ('head', 'nxt'): particle {_at(label < 0)} is in no cell's list"
    cell = np.zeros(n, np.int64)
    stride = 1
    for k in range(dim):
        cell += cellc[:, k].astype(np.int64) * stride
        stride *= int(ncell[k])
    wrong = label != cell
    if wrong.any():
        i = _at(wrong)
        return (
            f"cell lists: particle {i} is listed in cell {label[i]}, but 'cellc'[{i}] = "
            f"{cellc[i].tolist()} is cell {cell[i]}"
        )
    heads = head[head >= 0]
    if np.any(prv[heads] != -1):
        i = int(heads[_at(prv[heads] != -1)])
        return f"array 'prv'[{i}] = {prv[i]}, but particle {i} is first in its cell (-1 expected)"
    linked = np.flatnonzero(nxt >= 0)
    back = prv[nxt[linked]] != linked
    if back.any():
        i = int(linked[_at(back)])
        return (
            f"arrays 'nxt' and 'prv' disagree: nxt[{i}] = {nxt[i]} but prv[{nxt[i]}] = "
            f"{prv[nxt[i]]}"
        )
    diam = a["P"][:, D]
    listed = a["nbr"].shape[1] > 0
    # the cell scheme lists a particle by its position (within the crossing skin), the
    # neighbour scheme by its list centre
    skin = 0.0 if listed else cell_skin(cellw, diam.max())
    for k in range(dim):
        # (under gravity the records are in the falling frame: the lab is ½ g T² away)
        x = (
            a["centre"][:, k]
            if listed
            else a["P"][:, X + k] + 0.5 * a["gravity"][k] * a["P"][:, T] ** 2
        )
        inside = x - cellc[:, k] * cellw[k]  # in [-skin, cellw + skin]
        tol = 1e-6 * cellw[k]
        low, high = -skin - tol, cellw[k] + skin + tol
        if inside.min() < low or inside.max() > high:
            i = _at((inside < low) | (inside > high))
            return (
                f"particle {i} at coordinate {x[i]} on axis {k} lies outside its cell "
                f"{cellc[i].tolist()} (width {cellw[k]}, skin {skin})"
            )
    return None


def _neighbours(a, n, dim):
    nbr, count, centre = a["nbr"], a["count"], a["centre"]
    cap = nbr.shape[1]
    if cap == 0:
        return None  # the cell scheme: no lists (their shapes are checked)
    p = _range("count", count, 0, cap + 1, f" (the lists' capacity is {cap})")
    if p:
        return p
    used = np.arange(cap)[None, :] < count[:, None]
    members = nbr[used].astype(np.int64)
    owners = np.repeat(np.arange(n), count.astype(np.int64))
    if members.size and (members.min() < 0 or members.max() >= n):
        i = int(owners[_at((members < 0) | (members >= n))])
        return f"array 'nbr': the list of particle {i} holds an index outside 0..{n - 1}"
    if np.any(members == owners):
        i = int(owners[_at(members == owners)])
        return f"array 'nbr': particle {i} is in its own neighbour list"
    forward = owners * n + members
    if np.unique(forward).size != forward.size:
        return "array 'nbr': a neighbour list holds a particle twice"
    back = np.isin(members * n + owners, forward)
    if not back.all():
        i, j = int(owners[_at(~back)]), int(members[_at(~back)])
        return f"array 'nbr': particle {j} is in the list of {i} but not {i} in the list of {j}"
    return _finite_columns(
        "centre", centre, range(dim), ["list centre x", "list centre y", "list centre z"]
    )


def _events(a, n, dim):
    evp, evc = a["evp"], a["evc"]
    if a["nbr"].shape[1] > 0:
        ok = ((evp >= 0) & (evp < n)) | (evp == REBUILD_CODE) | (evp == NO_EVENT)
        what = f"a list rebuild ({REBUILD_CODE})"
    else:
        ok = ((evp >= 0) & (evp < n)) | ((evp < 0) & (evp >= -2 * dim)) | (evp == NO_EVENT)
        what = f"a cell wall code (-1..{-2 * dim})"
        walls = np.flatnonzero(a["wall_kind"] != 0)
        if walls.size:
            ok |= np.isin(evp, WALL_CODE - walls)
            what += f", a box wall code {(WALL_CODE - walls).tolist()}"
        if np.any(a["wall_kind"] == KIND_SINUSOIDAL) or a["shear"][0] != 0.0:
            ok |= evp == RECHECK_CODE
            what += f", a re-check ({RECHECK_CODE})"
        if a["kick_at"].shape[0]:
            ok |= evp == KICK_CODE
            what += f", a kick ({KICK_CODE})"
    if not ok.all():
        i = _at(~ok)
        return (
            f"array 'evp'[{i}] = {evp[i]} is neither a particle (0..{n - 1}), {what} "
            f"nor 'no event' ({NO_EVENT})"
        )
    own = evp == np.arange(n)
    if own.any():
        i = _at(own)
        return f"array 'evp'[{i}] = {i}: particle {i} cannot collide with itself"
    if evc.min() < -1:
        i = _at(evc < -1)
        return f"array 'evc'[{i}] = {evc[i]} is below -1 (a stamp is a collision count or -1)"
    pair = np.flatnonzero(evp >= 0)
    ahead = evc[pair] > a["ncoll"][evp[pair]]
    if ahead.any():
        i = int(pair[_at(ahead)])
        return (
            f"array 'evc'[{i}] = {evc[i]} is above the collision count "
            f"{a['ncoll'][evp[i]]} of its partner {evp[i]}"
        )
    return _candidates(a, n)


def _candidates(a, n):
    """The candidate collisions (``cand``): a partner that is another particle, none (−1) or
    unknown (−2), at a time that is not NaN; where the event is not a collision, the stamp is
    the candidate partner's and never above its collision count."""
    cand, evp, evc = a["cand"], a["evp"], a["evc"]
    partner = cand[:, 1]
    ok = ((partner >= -2) & (partner < n) & (partner == np.floor(partner))) & (
        partner != np.arange(n)
    )
    if not ok.all():
        i = _at(~ok)
        return (
            f"array 'cand'[{i}, 1] = {partner[i]} is neither another particle (0..{n - 1}), "
            "none (-1) nor unknown (-2)"
        )
    if np.isnan(cand[:, 0]).any():
        i = _at(np.isnan(cand[:, 0]))
        return f"array 'cand'[{i}, 0] is NaN (a candidate collision's time)"
    kept = np.flatnonzero((evp < 0) & (partner >= 0))
    owner = partner[kept].astype(np.int64)
    ahead = evc[kept] > a["ncoll"][owner]
    if ahead.any():
        i = int(kept[_at(ahead)])
        return (
            f"array 'evc'[{i}] = {evc[i]} is above the collision count "
            f"{a['ncoll'][int(partner[i])]} of its candidate partner {int(partner[i])}"
        )
    return None


def _calendar(a, n, dim):
    queue, hpos, qkey, qhead = a["queue"], a["hpos"], a["qkey"], a["qhead"]
    nb = qhead.shape[0]
    m, t0, width, cur, cursor, cursor_bucket = queue[:QOFF].reshape(-1)
    if not (_integral(m) and 0 <= m <= n):
        return f"the calendar's heap size queue[0, 0] = {m} is not an integer in [0, {n}]"
    if not (np.isfinite(t0) and np.isfinite(width) and width > 0):
        return (
            f"the calendar's origin queue[0, 1] = {t0} and bucket width queue[1, 0] = "
            f"{width} must be finite, the width positive"
        )
    if not (_integral(cur) and 0 <= cur <= nb - 1):
        return (
            f"the calendar's current bucket queue[1, 1] = {cur} is not an integer in [0, {nb - 1}]"
        )
    if not (
        _integral(cursor)
        and -1 <= cursor < n
        and _integral(cursor_bucket)
        and 0 <= cursor_bucket < nb
    ):
        return (
            f"the calendar's refill cursor queue[2] = ({cursor}, {cursor_bucket}) is not a "
            f"particle (or -1) and a bucket"
        )
    m, cur = int(m), int(cur)
    keys, ids = queue[QOFF : QOFF + m, KEY], queue[QOFF : QOFF + m, ID]
    if m and not (
        np.isfinite(ids).all() and (ids == np.floor(ids)).all() and ids.min() >= 0 and ids.max() < n
    ):
        s = _at(~(np.isfinite(ids) & (ids == np.floor(ids)) & (ids >= 0) & (ids < n)))
        return f"heap slot {s} of 'queue' holds {ids[s]}, not a particle index (0..{n - 1})"
    slot = hpos[:, 0]
    p = _range(
        "hpos",
        hpos,
        np.array([-nb, -1, -1]),
        np.array([m, n, n]),
        " (column 0: a heap slot or -1 - bucket; 1, 2: bucket-list links)",
    ) or _range("qhead", qhead, -1, n)
    if p:
        return p
    in_heap = np.flatnonzero(slot >= 0)
    if in_heap.shape[0] != m:
        return (
            f"array 'hpos' puts {in_heap.shape[0]} particles in the heap, the calendar's "
            f"header says {m}"
        )
    mismatch = ids[slot[in_heap]] != in_heap
    if mismatch.any():
        i = int(in_heap[_at(mismatch)])
        return (
            f"arrays 'hpos' and 'queue' disagree: hpos[{i}, 0] = {slot[i]}, but heap slot "
            f"{slot[i]} holds particle {ids[slot[i]]}"
        )
    if cur > 0 and np.any(qhead[:cur] >= 0):
        b = _at(qhead[:cur] >= 0)
        return (
            f"array 'qhead'[{b}] = {qhead[b]}: bucket {b} is below the current bucket "
            f"{cur} and must be empty"
        )
    label = np.empty(n, np.int64)
    twice = _walk(np.ascontiguousarray(qhead), np.ascontiguousarray(hpos[:, 1]), label)
    if twice >= 0:
        return (
            f"bucket lists ('qhead', 'hpos'[:, 1]): particle {twice} is reached twice (a "
            "list joins another or runs in a circle)"
        )
    wrong = label != np.maximum(-1 - slot, -1)  # the bucket, -1 for the heap
    if wrong.any():
        i = _at(wrong)
        where = f"heap slot {slot[i]}" if slot[i] >= 0 else f"bucket {-1 - slot[i]}"
        found = "no bucket's list" if label[i] < 0 else f"the list of bucket {label[i]}"
        return f"calendar: particle {i} is in {found}, but 'hpos'[{i}, 0] puts it in {where}"
    heads = qhead[qhead >= 0]
    if np.any(hpos[heads, 2] != -1):
        i = int(heads[_at(hpos[heads, 2] != -1)])
        return f"array 'hpos'[{i}, 2] = {hpos[i, 2]}, but particle {i} is first in its bucket"
    linked = np.flatnonzero((slot < 0) & (hpos[:, 1] >= 0))
    back = hpos[hpos[linked, 1], 2] != linked
    if back.any():
        i = int(linked[_at(back)])
        j = hpos[i, 1]
        return f"bucket links disagree: hpos[{i}, 1] = {j} but hpos[{j}, 2] = {hpos[j, 2]}"
    if m > 1:
        s = np.arange(1, m)
        low = keys[1:] < keys[(s - 1) >> 2]
        if low.any():
            s = int(s[_at(low)])
            return (
                f"'queue' is not a heap: slot {s} has time {keys[s]}, before its parent's "
                f"{keys[(s - 1) >> 2]}"
            )
    when = np.where(slot >= 0, keys[np.maximum(slot, 0)] if m else 0.0, qkey)
    now = a["fs"][T_NOW]
    early = ~(when >= now - _ROUND * (1.0 + abs(now)))
    if early.any():
        i = _at(early)
        return (
            f"calendar: particle {i}'s event time {when[i]} is NaN or before the engine time {now}"
        )
    never = (a["evp"] == NO_EVENT) & (when < np.inf)
    if never.any():
        i = _at(never)
        return f"particle {i} has no event ('evp' = {NO_EVENT}) but the finite event time {when[i]}"
    return None


def _model(a, n, dim):
    params = a["params"]
    p = _finite("params", params, " (restitution model parameters)")
    if p:
        return p
    # every lowered model (edmd.restitution) is (eps in [0, 1], t_c >= 0, constant >= 0)
    if not (0 <= params[0] <= 1 and np.all(params[1:] >= 0)):
        return (
            f"array 'params' = {params.tolist()}: a restitution model has eps in [0, 1] and "
            "non-negative parameters"
        )
    return _roughness(a, n, dim)


def _roughness(a, n, dim):
    """The lowered roughness model (edmd.roughness: kind, β, q, μ) and the spins it needs:
    rows exactly when the kind is rough, finite, ω_z only in 2D."""
    rough, spin = a["roughness"], a["spin"]
    p = _finite("roughness", rough, " (roughness model parameters)") or _finite(
        "spin", spin.reshape(-1)
    )
    if p:
        return p
    kind = rough[0]
    if kind not in (ROUGH_SMOOTH, ROUGH_CONSTANT, ROUGH_WALTON):
        return f"array 'roughness' = {rough.tolist()}: unknown roughness kind {kind}"
    if kind != ROUGH_SMOOTH and not (-1 <= rough[1] <= 1 and rough[2] > 0 and rough[3] >= 0):
        return (
            f"array 'roughness' = {rough.tolist()}: a rough model has beta in [-1, 1], "
            "a positive inertia factor q and a friction coefficient >= 0"
        )
    if (kind != ROUGH_SMOOTH) != (spin.shape[0] > 0):
        return (
            f"array 'spin' has {spin.shape[0]} rows, but the roughness kind {kind} needs "
            f"{n if kind != ROUGH_SMOOTH else 0}"
        )
    if dim == 2 and spin.shape[0] and np.any(spin[:, :2] != 0):
        i = _at(np.any(spin[:, :2] != 0, axis=1))
        return (
            f"array 'spin'[{i}] = {spin[i].tolist()}: a 2D spin has only its z component (column 2)"
        )
    return None


def _walls(a, n, dim):
    kind, params = a["wall_kind"], a["wall_params"]
    if kind.shape[0] == 0:
        return None
    p = (
        _range("wall_kind", kind, 0, 5)
        or _finite("wall_params", params)
        or _finite("wall_impulse", a["wall_impulse"])
        or _finite("wall_work", a["wall_work"])
    )
    if p:
        return p
    if np.any((kind[0::2] == 0) != (kind[1::2] == 0)) or not np.any(kind):
        return (
            f"array 'wall_kind' = {kind.tolist()}: an axis has walls at both ends or at "
            "neither, and a box with wall arrays has at least one walled axis"
        )
    for w in np.flatnonzero(kind):
        first, second = params[w, 0], params[w, 1]
        good = {
            1: 0 <= first <= 1,
            2: first > 0,
            3: 0 <= first <= 1 and second > 0,
            4: 0 <= first <= 1 and second >= 0 and params[w, 2] > 0,
        }[int(kind[w])]
        if not good:
            return (
                f"array 'wall_params'[{w}] = {params[w].tolist()} is not valid for a wall of "
                f"kind {kind[w]} (edmd.boundary)"
            )
    if np.any(a["wall_impulse"] < 0) or np.any(a["wall_hits"] < 0):
        return "arrays 'wall_impulse' and 'wall_hits' must be >= 0"
    P, box = a["P"], a["box"]
    dt = a["fs"][T_NOW] - P[:, T]
    now = a["fs"][T_NOW]
    for k in np.flatnonzero(kind[0::2]):
        x = P[:, X + k] + P[:, V + k] * dt + 0.5 * a["gravity"][k] * now * now
        r = 0.5 * P[:, D]
        slack = _ROUND * (1.0 + box[k])
        out = (x < r - slack) | (x > box[k] - r + slack)
        if out.any():
            i = _at(out)
            return (
                f"particle {i} reaches through a wall of axis {k}: its centre is at {x[i]}, "
                f"closer than its radius {r[i]} to 0 or {box[k]}"
            )
    return _behind_moving_walls(
        a,
        kind,
        params,
        x_of=lambda k: P[:, X + k] + P[:, V + k] * dt + 0.5 * a["gravity"][k] * now * now,
    )


def _behind_moving_walls(a, kind, params, x_of):
    """A message if a particle's centre is closer than its radius to a sinusoidal wall where
    that wall is now (A (1 − cos θ) inside its face, θ at the true time base + S t), beyond
    round-off and the least search step's overlap M δ²/2 (:data:`walls.SINE_MIN_STEP`)."""
    fs, box, r = a["fs"], a["box"], 0.5 * a["P"][:, D]
    true_now = fs[BASE] + fs[SCALE] * fs[T_NOW]
    for w in np.flatnonzero(kind == KIND_SINUSOIDAL):
        k = w // 2
        amp, om = params[w, 1], params[w, 2] * fs[SCALE]
        s = amp * (1.0 - np.cos(params[w, 2] * true_now + params[w, 3]))
        step = SINE_MIN_STEP * 2.0 * np.pi / om
        slack = _ROUND * (1.0 + box[k]) + (amp * om * om + abs(a["gravity"][k])) * step * step
        x = x_of(k)
        behind = (x < r + s - slack) if w % 2 == 0 else (x > box[k] - r - s + slack)
        if behind.any():
            i = _at(behind)
            return (
                f"particle {i} is behind the moving wall {w} of axis {k}: its centre is at "
                f"{x[i]}, the wall {s} inside its face, closer than the radius {r[i]}"
            )
    return None


def _gravity(a, n, dim):
    g = a["gravity"]
    p = _finite("gravity", g)
    if p:
        return p
    walled = a["wall_kind"][0::2] != 0 if a["wall_kind"].shape[0] else np.zeros(dim, bool)
    if np.any((g != 0) & ~walled):
        return f"array 'gravity' = {g.tolist()} points along an axis without walls"
    if np.any(g != 0) and a["fs"][SCALE] != 1.0:
        return "a run with gravity has velocity scale 1 (it never rescales)"
    return None


def _shear(a, n, dim):
    shear = a["shear"]
    p = _finite("shear", shear)
    if p:
        return p
    if shear[0] != 0.0:
        if a["wall_kind"].shape[0] or np.any(a["gravity"] != 0) or a["kick_at"].shape[0]:
            return "a sheared run (array 'shear'[0] != 0) has no walls, gravity or driving"
        if a["nbr"].shape[1] > 0:
            return "a sheared run (array 'shear'[0] != 0) uses the cell scheme"
    elif shear[1] != 0.0 or shear[2] != 0.0:
        return "array 'shear' holds work or transfer in an unsheared run"
    return None


def _drive(a, n, dim):
    kick_at, params = a["kick_at"], a["kick_params"]
    p = _finite("kick_params", params) or _finite("kick_work", a["kick_work"])
    if p:
        return p
    if a["kicks"][0] < 0:
        return f"array 'kicks' = {a['kicks'].tolist()} is negative"
    if kick_at.shape[0] == 0:
        if np.any(params != 0) or a["kicks"][0] != 0:
            return "arrays 'kick_params' and 'kicks' are not zero in an undriven run"
        return None
    if params[0] not in (1.0, 2.0) or not np.all(params[1:] > 0):
        return (
            f"array 'kick_params' = {params.tolist()}: a kind (1 or 2) and two positive parameters"
        )
    now = a["fs"][T_NOW]
    p = _finite("kick_at", kick_at)
    if p:
        return p
    early = kick_at < now - _ROUND * (1.0 + abs(now))
    if early.any():
        i = _at(early)
        return f"array 'kick_at'[{i}] = {kick_at[i]} is before the engine time {now}"
    engine_of = a["engine_of"]
    p = _range("engine_of", engine_of, 0, n)
    if p:
        return p
    if not np.array_equal(a["order"][engine_of], np.arange(n)):
        return "array 'engine_of' is not the inverse of 'order'"
    return None


def check_state(arrays: dict, n: int, dim: int) -> str | None:
    """None if the engine arrays ``arrays`` (of :data:`~edmd.engine.state.FIELDS`, at the shapes
    and dtypes :func:`~edmd.engine.state.check_arrays` checked) form a state the kernels can run,
    else a message that names the first array found inconsistent and how."""
    if dim not in (2, 3):
        return f"dim = {dim}: the engine simulates 2 or 3 dimensions" + _FIX
    if not 1 <= n < np.iinfo(INDEX).max:
        return f"n = {n}: the engine holds 1 to {np.iinfo(INDEX).max - 1} particles" + _FIX
    for part in (
        _scalars,
        _grid,
        _particles,
        _neighbours,
        _cells,
        _events,
        _calendar,
        _model,
        _walls,
        _drive,
        _gravity,
        _shear,
    ):
        problem = part(arrays, n, dim)
        if problem:
            return problem + _FIX
    return None


# ---------------------------------------------------------------------------- memory

#: bytes per particle that building a Simulation needs beyond its engine arrays (the spatial
#: sort's temporaries). Measured peak RSS, (N = 10⁶ − N = 10⁵) / 9·10⁵: 12 B (2D), 45 B (3D).
BUILD_BYTES = {2: 32, 3: 48}
#: peak bytes per particle of State.random by placement, measured the same way: RSA 154 B
#: (2D, η = 0.3) and 193 B (3D, η = 0.2); a lattice start with its melt (a Simulation) 426 B
#: (2D, η = 0.5) and 528 B (3D, η = 0.3)
PLACEMENT_BYTES = {"rsa": {2: 160, 3: 200}, "lattice": {2: 440, 3: 540}}
#: the environment variable that lifts the memory check (any value but "" and "0")
ALLOW_LARGE_ENV = "EDMD_ALLOW_LARGE"

_allowed = contextvars.ContextVar("edmd_allow_large", default=False)


def engine_bytes(n: int, dim: int, cells: int, capacity: int = 0, rough: bool = False) -> int:
    """Bytes of the engine arrays of :data:`~edmd.engine.state.FIELDS` for n particles in
    ``cells`` cells (about 185 B per particle in 2D; rough particles add 24 B of spins)."""
    size = sizes(n, dim, cells, capacity, rough=rough)
    total = 0
    for f in FIELDS:
        count = 1
        for s in shape_of(f, size):
            count *= int(s)
        total += np.dtype(f.dtype).itemsize * count
    return total


def simulation_bytes(n: int, dim: int, cells: int, capacity: int = 0, rough: bool = False) -> int:
    """Peak bytes of building a Simulation of n particles (its State not counted; ``capacity``
    the neighbour lists', 0 in the cell scheme; ``rough`` with spins)."""
    return engine_bytes(n, dim, cells, capacity, rough) + BUILD_BYTES[dim] * n


def random_state_bytes(n: int, dim: int, method: str = "rsa") -> int:
    """Peak bytes of State.random for n particles placed by ``method`` ("rsa" or "lattice")."""
    return PLACEMENT_BYTES[method][dim] * n


def _read_int(path):
    try:
        with open(path) as f:
            text = f.read().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available_memory() -> tuple[int, str] | None:
    """(bytes, where from) that a new allocation can use without swapping: MemAvailable of
    /proc/meminfo (else the physical memory), less if a control group limits the process;
    None if nothing is known."""
    found = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found = (int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo")
    except (OSError, ValueError, IndexError):
        pass
    if found is None:
        try:
            found = (os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "physical memory")
        except (ValueError, OSError, AttributeError):
            pass
    for limit, usage in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ):
        lim, used = _read_int(limit), _read_int(usage)
        if lim is not None and used is not None and lim < 1 << 60:
            free = max(lim - used, 0)
            if found is None or free < found[0]:
                found = (free, f"the control group's limit ({limit})")
    return found


def large_allowed() -> bool:
    """True inside :func:`allow_large` or with the environment variable EDMD_ALLOW_LARGE set."""
    return _allowed.get() or os.environ.get(ALLOW_LARGE_ENV, "") not in ("", "0")


@contextlib.contextmanager
def allow_large(allow: bool = True):
    """Within the block, :func:`require_memory` lets systems larger than the memory through."""
    token = _allowed.set(bool(allow) or _allowed.get())
    try:
        yield
    finally:
        _allowed.reset(token)


def _gib(b) -> str:
    return f"{b / 2**30:.3g} GiB"


def require_memory(need: int, what: str, error=None, override="") -> None:
    """Raise ``error`` (default InvalidParameterError) at once if ``need`` bytes exceed the
    memory available, unless :func:`large_allowed`: such a run would swap for hours or be
    killed. ``override`` names the keyword that lifts the check, if the caller has one."""
    if large_allowed():
        return
    have = available_memory()
    if have is None or need <= have[0]:
        return
    if error is None:
        error = InvalidParameterError
    how = f"pass {override} or set" if override else "set"
    raise error(
        f"{what} needs about {_gib(need)} of memory, but {_gib(have[0])} is available "
        f"({have[1]}): it would swap or be killed. Use fewer particles or a machine with more "
        f"memory, or {how} {ALLOW_LARGE_ENV}=1 in the environment to try anyway"
    )
