"""Prediction: the next event of one particle (:func:`predict`).

The event is stored as a code in ``events.partner`` (a collision partner, a cell wall or none;
the codes are listed in :mod:`edmd.engine.events`).
"""

import numpy as np

from .cells import crossing_time
from .drive import driven
from .events import KICK_CODE, REBUILD_CODE, RECHECK_CODE, crossing_code, listed, wall_code
from .geometry import collision_time
from .gravity import crossing_time_falling, wall_time_falling
from .jit import kernel
from .layout import D, T, V, X
from .neighbours import predict_listed
from .prefetch import prefetch
from .shear import COLUMNS, first_column, image_velocity, in_boundary_row, offset_at, recheck_time
from .state import set_event, set_event_candidate
from .walls import sine_walls_time, wall_time, walled

INF = np.inf


@kernel(inline="always")
def _periodic(c, n, length):
    """Cell coordinate c wrapped into [0, n) and the image shift that goes with it (``length``
    is the axis's period: NaN across a wall, so that no pair through it ever meets)."""
    if c < 0:
        return c + n, -length
    if c >= n:
        return c - n, length
    return c, 0.0


@kernel(inline="always")
def _scan_cell(j, i, t, P, nxt, xs, ys, zs, vxi, vyi, vzi, di, dim, best, partner):
    """Earliest collision before ``best`` of particle i with the members of one cell list
    (first member j); (xs, ys, zs) is i's position minus the cell's image shift. ``dim`` is a
    constant at every call, so the compiler drops the z arithmetic in 2D.

    Every pair's time is computed without branches: whether a pair approaches is a coin flip
    the processor would mispredict, and the cell size (:func:`cells.cell_width`) keeps the
    candidates per prediction at a handful, where branch-free is the faster way.
    """
    while j >= 0:
        if j != i:
            dtj = t - P[j, T]
            vxj = P[j, V]
            vyj = P[j, V + 1]
            dx = xs - (P[j, X] + vxj * dtj)
            dy = ys - (P[j, X + 1] + vyj * dtj)
            dvx = vxi - vxj
            dvy = vyi - vyj
            dz = 0.0
            dvz = 0.0
            if dim == 3:
                vzj = P[j, V + 2]
                dz = zs - (P[j, X + 2] + vzj * dtj)
                dvz = vzi - vzj
            tc = collision_time(dx, dy, dz, dvx, dvy, dvz, 0.5 * (di + P[j, D]))
            if tc < best:
                best = tc
                partner = j
        j = nxt[j]
    return best, partner


@kernel()
def _visit_image_row(i, t, P, grid, row, n, xi, ys, zs, vxi, vyi, vzi, di, dim, best, partner):
    """:func:`_visit_cells` for one row of cells seen through a Lees–Edwards boundary: the row
    of images above (``n`` = 1) or below (−1), whose cells (linear index ``row`` + column) are
    shifted by n δ along x and move n γ̇ L_y faster; the :data:`~edmd.engine.shear.COLUMNS`
    columns from :func:`~edmd.engine.shear.first_column` hold every partner until the
    re-check (:mod:`edmd.engine.shear`). ``ys``, ``zs``: i's coordinates less the image
    shifts of y and z. Compiled apart: only particles in the two boundary rows come here."""
    cellc = grid.cellc
    head = grid.head
    ncol = grid.ncell[0]
    length = grid.box[0]
    delta = offset_at(grid, t)
    du = n * image_velocity(grid)
    b0 = first_column(cellc[i, 0], n, delta, grid.cellw[0])
    for q in range(COLUMNS):
        b = b0 + q
        wraps = b // ncol
        cx = b - wraps * ncol
        sx = wraps * length + n * delta
        best, partner = _scan_cell(
            head[cx + row],
            i,
            t,
            P,
            grid.nxt,
            xi - sx,
            ys,
            zs,
            vxi - du,
            vyi,
            vzi,
            di,
            dim,
            best,
            partner,
        )
    return best, partner


@kernel()
def _visit_sheared(i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, best, partner):
    """The scan of :func:`_visit_cells` for a particle in a boundary row of a sheared box: the
    rows of image cells through the sliding boundary by :func:`_visit_image_row`, the others as
    in the periodic box (plain loops: only the particles of two rows of cells come here)."""
    cellc = grid.cellc
    ncell = grid.ncell
    period = grid.period
    three = ncell.shape[0] == 3
    dim = 3 if three else 2
    for oz in range(3 if three else 1):
        cz, sz = 0, 0.0
        if three:
            cz, sz = _periodic(cellc[i, 2] + oz - 1, ncell[2], period[2])
        for oy in range(3):
            cyr = cellc[i, 1] + oy - 1
            cy, sy = _periodic(cyr, ncell[1], period[1])
            row = ncell[0] * (cy + ncell[1] * cz)
            if cy != cyr:
                best, partner = _visit_image_row(
                    i,
                    t,
                    P,
                    grid,
                    row,
                    1 if cyr > cy else -1,
                    xi,
                    yi - sy,
                    zi - sz,
                    vxi,
                    vyi,
                    vzi,
                    di,
                    dim,
                    best,
                    partner,
                )
                continue
            for ox in range(3):
                cx, sx = _periodic(cellc[i, 0] + ox - 1, ncell[0], period[0])
                best, partner = _scan_cell(
                    grid.head[cx + row],
                    i,
                    t,
                    P,
                    grid.nxt,
                    xi - sx,
                    yi - sy,
                    zi - sz,
                    vxi,
                    vyi,
                    vzi,
                    di,
                    dim,
                    best,
                    partner,
                )
    return best, partner


@kernel(inline="always")
def _visit_cells(scan, i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, best, partner):
    """Visit the 3^d cells around particle i's cell: with ``scan`` test i against every member
    (:func:`_scan_cell`, the result is the earliest collision before ``best``), without it only
    ask for the record of each cell's first member (an empty cell asks for i's own record, which
    is cached: no branch). ``scan`` is a constant at each call, so each use compiles to its own
    loop. The 2D and 3D loops are written out separately so that each compiles without the
    other's arithmetic."""
    cellc = grid.cellc
    head = grid.head
    nxt = grid.nxt
    period = grid.period
    ncell = grid.ncell
    if ncell.shape[0] == 2:
        for oy in range(3):
            cy, sy = _periodic(cellc[i, 1] + oy - 1, ncell[1], period[1])
            row = ncell[0] * cy
            for ox in range(3):
                cx, sx = _periodic(cellc[i, 0] + ox - 1, ncell[0], period[0])
                h = head[cx + row]
                if scan:
                    best, partner = _scan_cell(
                        h, i, t, P, nxt, xi - sx, yi - sy, 0.0, vxi, vyi, 0.0, di, 2, best, partner
                    )
                else:
                    prefetch(P, h if h >= 0 else i)
    else:
        for oz in range(3):
            cz, sz = _periodic(cellc[i, 2] + oz - 1, ncell[2], period[2])
            for oy in range(3):
                cy, sy = _periodic(cellc[i, 1] + oy - 1, ncell[1], period[1])
                row = ncell[0] * (cy + ncell[1] * cz)
                for ox in range(3):
                    cx, sx = _periodic(cellc[i, 0] + ox - 1, ncell[0], period[0])
                    h = head[cx + row]
                    if scan:
                        best, partner = _scan_cell(
                            h,
                            i,
                            t,
                            P,
                            nxt,
                            xi - sx,
                            yi - sy,
                            zi - sz,
                            vxi,
                            vyi,
                            vzi,
                            di,
                            3,
                            best,
                            partner,
                        )
                    else:
                        prefetch(P, h if h >= 0 else i)
    return best, partner


@kernel(inline="always")
def _visit_layer(scan, crossed, i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, best, partner):
    """:func:`_visit_cells` for the 3^(d−1) cells that particle i has just come next to by
    crossing wall ``crossed`` of its old cell: the layer of its new neighbourhood one cell
    further along the crossing's axis (the other cells were next to its old cell too).

    Written apart from :func:`_visit_cells` on purpose: one function for both, with the fixed
    axis an argument that is constant at the full scans, ran the same events 4–7 % slower
    (benchmarks/RESULTS.md)."""
    cellc = grid.cellc
    head = grid.head
    nxt = grid.nxt
    period = grid.period
    ncell = grid.ncell
    k = crossed // 2
    step = 2 * (crossed % 2) - 1
    if ncell.shape[0] == 2:
        for q in range(3):
            ox = step if k == 0 else q - 1
            oy = q - 1 if k == 0 else step
            cy, sy = _periodic(cellc[i, 1] + oy, ncell[1], period[1])
            cx, sx = _periodic(cellc[i, 0] + ox, ncell[0], period[0])
            h = head[cx + ncell[0] * cy]
            if scan:
                best, partner = _scan_cell(
                    h, i, t, P, nxt, xi - sx, yi - sy, 0.0, vxi, vyi, 0.0, di, 2, best, partner
                )
            else:
                prefetch(P, h if h >= 0 else i)
    else:
        for q in range(9):
            a = q % 3 - 1
            b = q // 3 - 1
            ox = step if k == 0 else a
            oy = step if k == 1 else (a if k == 0 else b)
            oz = step if k == 2 else b
            cz, sz = _periodic(cellc[i, 2] + oz, ncell[2], period[2])
            cy, sy = _periodic(cellc[i, 1] + oy, ncell[1], period[1])
            cx, sx = _periodic(cellc[i, 0] + ox, ncell[0], period[0])
            h = head[cx + ncell[0] * (cy + ncell[1] * cz)]
            if scan:
                best, partner = _scan_cell(
                    h,
                    i,
                    t,
                    P,
                    nxt,
                    xi - sx,
                    yi - sy,
                    zi - sz,
                    vxi,
                    vyi,
                    vzi,
                    di,
                    3,
                    best,
                    partner,
                )
            else:
                prefetch(P, h if h >= 0 else i)
    return best, partner


@kernel(inline="always")
def _layer_of(i, crossed, particles, grid, events):
    """The wall ``crossed`` if the prediction of particle i after that crossing may scan only
    the new layer of cells (:func:`_visit_layer`), else −1: its candidate collision from the
    last prediction (``events.cand``) must be known and still valid (the partner has not
    collided since; none at all is valid too). Pairs with any particle that changed since are
    then predicted by that particle, and those with the unchanged ones met no earlier than the
    candidate. Only in the periodic cell scheme without a field or shear."""
    if crossed < 0 or grid.g_norm > 0.0 or grid.jump != 0.0:
        return -1
    p = int(events.cand[i, 1])
    if p == -1:
        return crossed
    if p >= 0 and particles.ncoll[p] == events.stamp[i]:
        return crossed
    return -1


@kernel(inline="always", error_model="numpy")
def predict(i, t, particles, grid, nb, events, crossed):
    """The time of the earliest event of particle i after time t (a collision, a cell crossing,
    a hit of a box wall, a re-check of a moving wall, a random kick, or in the neighbour scheme
    a list rebuild); its partner code and the partner's collision counter go to
    ``events.partner[i]``, ``events.stamp[i]`` (the time itself lives only in the event
    calendar). The neighbour scheme goes to :func:`~edmd.engine.neighbours.predict_listed`, a
    particle in a boundary row of a sheared box to :func:`predict_sheared`; what follows here
    is the cell scheme.

    Particle i must be synchronised to t (``P[i, T] == t``); every other particle j is taken at
    its own clock and moved along its straight line to t. A neighbour cell across the periodic
    boundary is seen through the image shift of the *cell offset*, not the minimum image, so
    that the pair is treated in the image in which it can meet while both stay in their cells.

    The cells are visited twice. The walk of the cell lists stalls on every list's end, a
    branch the processor guesses wrong about as often as right (0–3 members per cell), and a
    wrong guess stops it from running ahead to the loads of the cells after it, so that their
    cache misses would queue one behind the other. The first visit only asks for every cell's
    first member, so that those misses overlap (+23–35 % at N = 10⁵, benchmarks/RESULTS.md).

    After a crossing of cell wall ``crossed`` (−1: none) the collision part may start from the
    candidate of the last prediction and scan only the new layer of cells
    (:func:`_layer_of`, :func:`_visit_layer`); the earliest collision is kept whenever the
    event is not one (:func:`~edmd.engine.state.set_event_candidate`).

    One function, not a dispatcher around an inlined cell prediction: Numba copies an inlined
    callee's IR block by block with its whole scope, so each level of inlining a large body
    costs time quadratic in its size (the first run's compile, benchmarks/RESULTS.md).
    """
    if listed(nb):
        return predict_listed(i, t, particles, grid, nb, events, REBUILD_CODE)
    if grid.jump != 0.0 and in_boundary_row(grid, i):
        # a run-time test, predicted right; the inlined prediction stays that of the periodic
        # box (edmd.engine.shear.sheared)
        return predict_sheared(i, t, particles, grid, events)
    P = particles.P
    three = grid.cellw.shape[0] == 3
    xi = P[i, X]
    yi = P[i, X + 1]
    zi = P[i, X + 2] if three else 0.0
    vxi = P[i, V]
    vyi = P[i, V + 1]
    vzi = P[i, V + 2] if three else 0.0
    di = P[i, D]
    layer = _layer_of(i, crossed, particles, grid, events)
    if layer >= 0:
        _visit_layer(False, layer, i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, 0.0, 0)
    else:
        _visit_cells(False, i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, 0.0, 0)
    if grid.g_norm > 0.0:
        best, wall = crossing_time_falling(P, grid.cellc, i, grid.cellw, grid.skin, grid.gravity, t)
    else:
        best, wall = crossing_time(P, grid.cellc, i, grid.cellw, grid.skin)
    partner = crossing_code(wall)
    if walled(grid.walls):
        # a wall is always met before the crossing of the edge cell's outer face behind it
        if grid.g_norm > 0.0:
            tw, w = wall_time_falling(P, i, grid.box, grid.walls, grid.gravity, t)
        else:
            tw, w = wall_time(P, i, grid.box, grid.walls)
        if tw < best:
            best = tw
            partner = wall_code(w)
        if grid.walls.moving:
            tw, w, hit = sine_walls_time(P, i, grid.box, grid.walls, grid.gravity, t, best)
            if tw < best:
                best = tw
                partner = wall_code(w) if hit else RECHECK_CODE
    if driven(events):
        tk = events.kick_at[i] - t
        if tk < best:
            best = max(tk, 0.0)
            partner = KICK_CODE
    if layer >= 0:
        tc, candidate = _visit_layer(
            True,
            layer,
            i,
            t,
            P,
            grid,
            xi,
            yi,
            zi,
            vxi,
            vyi,
            vzi,
            di,
            max(events.cand[i, 0] - t, 0.0),
            int(events.cand[i, 1]),
        )
    else:
        tc, candidate = _visit_cells(True, i, t, P, grid, xi, yi, zi, vxi, vyi, vzi, di, INF, -1)
    if tc < best:
        best = tc
        partner = candidate
    set_event_candidate(i, t, partner, tc, candidate, particles, events)
    return t + best


@kernel(error_model="numpy")
def predict_sheared(i, t, particles, grid, events):
    """:func:`predict` of a particle in the top or bottom row of cells of a sheared box (a
    periodic box in the cell scheme: no walls, field or kicks): the earliest of its cell
    crossing, its collisions with partners seen through the sliding boundary too, and the
    re-check when the offset has moved by half a cell (:mod:`edmd.engine.shear`). Compiled
    apart from the loop, without its prefetching or branch-free tricks."""
    P = particles.P
    best, wall = crossing_time(P, grid.cellc, i, grid.cellw, grid.skin)
    partner = crossing_code(wall)
    tr = recheck_time(grid)
    if tr < best:
        best = tr
        partner = RECHECK_CODE
    three = grid.cellw.shape[0] == 3
    best, partner = _visit_sheared(
        i,
        t,
        P,
        grid,
        P[i, X],
        P[i, X + 1],
        P[i, X + 2] if three else 0.0,
        P[i, V],
        P[i, V + 1],
        P[i, V + 2] if three else 0.0,
        P[i, D],
        best,
        partner,
    )
    set_event(i, partner, particles, events)
    return t + best
