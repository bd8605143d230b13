"""P_n(t_k) for the `safe` profile as a quadratic programme.

The plan is a uniform cubic B-spline over [t0, t0 + Tp] with ``knots``
segments that starts in the robot's committed state at t0 and ends at rest
(its last three control points coincide), so every plan is a committed
trajectory that is safe to follow to the end. Every constraint is linear in
the free control points and exact over whole intervals (Bernstein points,
``core.bezier``), never sampled:

* speed and acceleration within inscribed polygons of the limit discs;
* the plan no longer than ``leash``, so that from any moment on the rest of
  the plan stays within ``leash`` of where the robot is (``docs/safety.md``
  says why). The length bounded is that of the polygon p0, b1, P2, P3, ...,
  P_m: the start, the first piece's second Bernstein point (on the edge
  P1 P2), then the B-spline control points up to the last distinct one.
  The pieces' Bernstein polygons cut its corners (each piece's end point is
  the midpoint of a chord across the corner at a control point), so they,
  and the curve inside them, are no longer; and every Bernstein point lies
  on them, within that length of p0. Only the edges from P2 on move with
  the free points: one length unknown per free point;
* on its side of each separating line (``core.separation``) with ``margin``;
* within the radio reach of the robot it must stay near, inside an
  inscribed polygon with a corner towards the goal, or towards the robot
  when only that one holds where it is (``_oriented``; hard, or with one
  slack variable when ``soft_near``).

The cost is the paper's |p(t0 + Tp) - goal|^2 plus ``progress`` times the
mean squared distance to the goal over the horizon (so that moving now beats
moving later) and a small ``smooth`` term on the accelerations; ``bias``
adds a linear pull of the whole plan in a direction (the right-hand rule).

DAQP (a dual active-set solver in C) solves it, seeing the range
polygons' rows only as the answer breaks them (``_qp``); the solution is
then checked against every row, so a plan is accepted only if it meets
them all. Rows are built
in batches over all pieces at once, and ``solve_each`` shares what the
options of one round (the access robot and each relay) have in common.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .bezier import mul, piece_map, piece_maps, polygon_normals
from .bspline import BASIS, initial_points
from .memo import IdentityMemo
from .separation import Family, locals_at, sorted_unique
from .trajectory import Trajectory

SIDES = 16          # of the polygons inscribed in the speed, acceleration and range discs
ROW_TOLERANCE = 1e-5  # m (or m/s, m/s^2): what a solution may miss a row by; DAQP meets rows to
                      # about 1e-6, and the margins of docs/safety.md are 100 times this
SOFT_WEIGHT = 1e4   # on the squared range slack of the relaxed form
LAZY_PASSES = 8     # rounds of adding broken rows before DAQP gets them all at once
FEW_BROKEN = 96    # rows: up to this many broken rows are all added at once
MOVING = 0.05       # m/s: a robot stayed near moves if its plan is ever faster than this
KEEP_EDGE = 1e-3    # m: keep_reach never lets a robot closer than this to the reach
KEEP_SLACK = 1e-6   # m: ... and grows the polygon this much past where the robot is
LAZY_SLACK = 1e-9   # m: how far a row left out may be missed before it is added
LEASH_SLACK = 1e-3  # m at least: see _leash_slack
_NORMALS = polygon_normals(SIDES)
_NORMALS_X, _NORMALS_Y = _NORMALS[:, 0].copy(), _NORMALS[:, 1].copy()
_INNER = float(np.cos(np.pi / SIDES))
_ORIGIN = np.zeros(2)


def _towards(direction: np.ndarray) -> np.ndarray:
    """The range polygon's normals, turned so that a corner (where the
    polygon reaches the full radius) points along ``direction``: from the
    robot to stay near towards the goal, the way the plan wants to go."""
    dx, dy = float(direction[0]), float(direction[1])
    norm = float(np.hypot(dx, dy))
    if norm < 1e-9:
        return _NORMALS
    c, s = dx / norm, dy / norm  # the normals at angles 2 pi (k + 1/2) / SIDES, turned by
    e = np.empty((SIDES, 2))     # the angle of ``direction``
    e[:, 0] = c * _NORMALS_X - s * _NORMALS_Y
    e[:, 1] = s * _NORMALS_X + c * _NORMALS_Y
    return e


@dataclass(frozen=True, eq=False)
class Problem:
    t0: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    goal: np.ndarray
    horizon: float
    knots: int
    max_speed: float
    max_accel: float
    radius: float
    leash: float = np.inf
    lines: tuple = ()          # per robot kept clear of, its lines (a separation.Family or Lines)
    near: tuple = ()           # ((Trajectory, reach m), ...): stay within reach of these
    soft_near: bool = False
    soft_fade: float = 1.0     # relaxed form: the share of the slack the plan's end may use,
                               # all of it at t0 and less in step along the horizon (1: the
                               # same everywhere), so that a robot out of reach plans its way back
    margin: float = 1e-3       # m, kept from every separating line
    range_margin: float = 0.1  # m, taken off the radio reach while the robot stayed near moves
    range_margin_rest: float = 0.02  # m, ... and while it rests (docs/model.md)
    keep_reach: bool = False   # may stay where it is inside the reach of a resting robot,
                               # though within range_margin_rest of its edge (docs/model.md)
    progress: float = 0.5
    smooth: float = 0.01
    bias: np.ndarray = field(default_factory=lambda: np.zeros(2))
    soft_lines: tuple = ()     # indices into lines: those the slack may break (best effort,
                               # core.safe_round._braking_lines); the slack is then the most
                               # any of them is broken by, and the cost makes it as small as it can


@dataclass(frozen=True, eq=False)
class Solution:
    ok: bool
    trajectory: Trajectory | None
    cost: float
    slack: float      # m beyond the radio reach (relaxed form), 0 when hard
    rows: int
    status: int
    near_binds: bool = True  # a range row is active at the optimum (else, without them, the
                             # plan would be the same: no other robot to stay near does better)


@dataclass(frozen=True, eq=False)
class _Structure:
    """What a problem's rows and cost owe to its knots and segment length
    alone, computed once. Unknowns z = (X_x, X_y, edge lengths, slack): the
    F free control points, then what the leash and the relaxed form add.
    A fixed part is always a map of the three initial control points g0."""

    h: float
    nfree: int
    free: np.ndarray        # (M, 4, F): segment j's power coefficients from X
    fixed: np.ndarray       # (M, 4, 3): ... and from g0
    limit_x: np.ndarray     # (R, 2F) speed and acceleration rows (Bernstein points)
    limit_g: np.ndarray     # (R, 3, 2): their constant parts n . (map @ g0) as maps
    limit_speed: np.ndarray  # (R,) bool: a speed row (else acceleration)
    pos_w: np.ndarray       # (P, F) position Bernstein points from X
    pos_g: np.ndarray       # (P, 3) ... and from g0
    pos_sum: np.ndarray
    pos_gram: np.ndarray
    acc_w: np.ndarray       # (A, F) acceleration at segment ends from X
    acc_g: np.ndarray       # (A, 3)
    acc_gram: np.ndarray
    edge_g: np.ndarray      # (E', 3) fixed parts of the leash polygon's edges
    moved: np.ndarray       # (E',) bool: edges the free points move
    length_x: np.ndarray    # (E, K, 2F) X part of the edge-length rows (moved edges)


def _polygon_x(w: np.ndarray, e: np.ndarray = _NORMALS) -> np.ndarray:
    """n_k . (w @ X) as rows (P, K, 2F) over the free points X."""
    return np.concatenate([w[:, None, :] * e[None, :, 0, None],
                           w[:, None, :] * e[None, :, 1, None]], axis=2)


@lru_cache(maxsize=64)
def _structure(knots: int, h: float) -> _Structure:
    m = knots
    nfree = m - 2
    g = np.zeros((m + 3, nfree + 3))  # control points from (X, g0)
    for i in range(3, m):
        g[i, i - 3] = 1.0
    g[m:, nfree - 1] = 1.0
    for i in range(3):
        g[i, nfree + i] = 1.0
    scale = np.array([1.0, 1 / h, 1 / h ** 2, 1 / h ** 3])[:, None]
    basis = scale * BASIS
    seg = np.stack([mul(basis, g[j:j + 4]) for j in range(m)])  # (M, 4, F + 3)
    vel = np.array([[0.0, 1, 0, 0], [0, 1, h, 0], [0, 1, 2 * h, 3 * h * h]])
    acc = np.array([[0.0, 0, 2, 0], [0, 0, 2, 6 * h]])
    # velocity is continuous, so a segment's last Bernstein point is the
    # next one's first: each point once (and acceleration at the knots once)
    vpts = np.vstack([mul(vel[:2], q) for q in seg] + [mul(vel[2:], seg[-1])])
    apts = np.vstack([mul(acc[:1], q) for q in seg] + [mul(acc[1:], seg[-1])])
    rows_x, rows_g, speed = [], [], []
    for pts, is_speed in ((vpts, True), (apts, False)):
        x = _polygon_x(pts[:, :nfree]).reshape(len(pts) * SIDES, -1)
        gmap = (pts[:, None, nfree:, None] * _NORMALS[None, :, None, :]).reshape(-1, 3, 2)
        keep = np.any(x != 0.0, axis=1)  # rows no unknown moves are facts, not constraints
        rows_x.append(x[keep])
        rows_g.append(gmap[keep])
        speed.append(np.full(int(keep.sum()), is_speed))
    bz0 = piece_map(0.0, h)
    pos = np.vstack([mul(bz0, q) for q in seg])
    accw = np.vstack([mul(acc, q) for q in seg])
    # the leash's polygon: p0, the first piece's second Bernstein point, then
    # the B-spline control points from the third to the last distinct one
    # (the module's docstring says why its length bounds the plan's)
    corners = np.vstack([pos[:2], g[2:m + 1]])
    edges = corners[1:] - corners[:-1]
    moved = np.any(edges[:, :nfree] != 0.0, axis=1)
    pos_w = pos[:, :nfree]
    acc_w = accw[:, :nfree]
    return _Structure(h, nfree, seg[:, :, :nfree], seg[:, :, nfree:], np.vstack(rows_x),
                      np.concatenate(rows_g), np.concatenate(speed), pos_w, pos[:, nfree:],
                      pos_w.sum(0), np.einsum("pi,pj->ij", pos_w, pos_w), acc_w, accw[:, nfree:],
                      np.einsum("pi,pj->ij", acc_w, acc_w), edges[:, nfree:], moved,
                      _polygon_x(edges[moved, :nfree]))


def _line_pieces(pb: Problem, h: float, t0s: np.ndarray, t1s: np.ndarray) -> tuple:
    """Every (line, plan segment) overlap of lines on [t0s, t1s): line
    index, segment, offset in the segment, duration."""
    s0 = pb.t0 + np.arange(pb.knots) * h
    a = np.maximum(s0[None, :], np.maximum(t0s, pb.t0)[:, None])
    b = np.minimum(s0[None, :] + h, np.minimum(t1s, pb.t0 + pb.horizon)[:, None])
    li, j = np.nonzero(b > a + 1e-12)
    a = a[li, j]
    return li, j, a - s0[j], b[li, j] - a


def _segments(pb: Problem, h: float, times: np.ndarray) -> tuple:
    """The pieces of the horizon cut at the plan's knots and at ``times``:
    segment, offset in it, duration, start."""
    t_end = pb.t0 + pb.horizon
    s = pb.t0 + np.arange(pb.knots + 1) * h
    cuts = sorted_unique(np.concatenate([s, times[(times > pb.t0) & (times < t_end)]]))
    a, b = cuts[:-1], cuts[1:]
    keep = b > a + 1e-12
    a, b = a[keep], b[keep]
    j = np.minimum(np.maximum(s.searchsorted(a, side="right") - 1, 0), pb.knots - 1)
    return j, a - s[j], b - a, a


class _Rows:
    """Blocks of rows A z <= b over z = (X_x, X_y, edge lengths, slack)."""

    def __init__(self, nfree: int, edges: int, slack: bool):
        self.f = nfree
        self.n = 2 * nfree + edges + slack
        self.edges = edges
        self.slack = slack
        self.blocks: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.first: list[bool] = []
        self.sides: list[int | np.ndarray] = []

    def add(self, rows_x: np.ndarray, rhs: np.ndarray, extra: dict | None = None,
            first: bool = False, sides: int | np.ndarray = 1) -> None:
        """Rows given on the X part (R, 2F); ``extra`` sets other columns
        (column offset after X -> (R,) values)."""
        keep = (rows_x != 0.0).any(axis=1)  # rows no unknown moves are facts, not constraints
        for values in (extra or {}).values():
            keep |= values != 0.0
        if not keep.all():
            rows_x, rhs = rows_x[keep], rhs[keep]
            extra = {c: v[keep] for c, v in (extra or {}).items()}
            if isinstance(sides, np.ndarray):
                sides = sides[keep]
        rows = np.zeros((len(rows_x), self.n))
        rows[:, :2 * self.f] = rows_x
        for col, values in (extra or {}).items():
            rows[:, 2 * self.f + col] = values
        self.append(rows, rhs, first, sides)

    def append(self, rows: np.ndarray, rhs: np.ndarray, first: bool = False,
               sides: int = 1) -> None:
        """Whole rows; ``first``: in the QP's first working set; ``sides``:
        consecutive rows that are one point's polygon (``_qp``), or each
        row's point as an array."""
        self.blocks.append(rows)
        self.rhs.append(np.asarray(rhs, float))
        self.first.append(first)
        self.sides.append(sides)

    def working(self) -> np.ndarray:
        """Which rows are in the QP's first working set."""
        if not self.rhs:
            return np.zeros(0, bool)
        return np.repeat(np.array(self.first, bool), [len(r) for r in self.rhs])

    def groups(self) -> np.ndarray:
        """A group per row: the sides of one point's polygon share one (``_qp``)."""
        group, base = [], 0
        for r, sides in zip(self.rhs, self.sides):
            if isinstance(sides, np.ndarray):
                group.append(base + sides)
                base += int(sides.max()) + 1 if len(sides) else 0
                continue
            group.append(base + np.arange(len(r)) // sides)
            base += -(-len(r) // sides)
        return np.concatenate(group) if group else np.zeros(0, int)

    def count(self) -> int:
        return sum(len(r) for r in self.rhs)

    def copy(self) -> "_Rows":
        new = _Rows(self.f, self.edges, self.slack)
        new.blocks, new.rhs = list(self.blocks), list(self.rhs)
        new.first, new.sides = list(self.first), list(self.sides)
        return new

    def matrix(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.blocks:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.ascontiguousarray(np.vstack(self.blocks)), np.concatenate(self.rhs)


def _beyond_rows(rows: _Rows, pb: Problem, st: _Structure, q0: np.ndarray) -> None:
    """The plan on its side of every separating line, with ``margin``."""
    if not pb.lines:
        return
    families = [Family.of(family) for family in pb.lines]
    if len(families) == 1:
        t0s, t1s, normal, split = (families[0].t0, families[0].t1, families[0].normal,
                                   families[0].split)
    else:
        t0s = np.concatenate([f.t0 for f in families])
        t1s = np.concatenate([f.t1 for f in families])
        normal = np.concatenate([f.normal for f in families])
        split = np.concatenate([f.split for f in families])
    soft = None  # per line: the slack may break it (pb.soft_lines)
    if pb.soft_lines:
        soft = np.isin(np.repeat(np.arange(len(families)), [len(f) for f in families]),
                       pb.soft_lines)
    live = t1s > np.maximum(t0s, pb.t0)
    if not live.all():
        if not live.any():
            return
        t0s, t1s, normal, split = t0s[live], t1s[live], normal[live], split[live]
        soft = None if soft is None else soft[live]
    li, j, d, dt = _line_pieces(pb, st.h, t0s, t1s)
    t_end = pb.t0 + pb.horizon
    past = (t1s > t_end).nonzero()[0]  # lines still in force when the plan rests at its end
    k = past[np.isfinite(t1s[past])]   # ... that end: their split's largest value after t_end
    a = np.maximum(np.maximum(t0s[k], pb.t0), t_end)
    # one batch of maps: the plan's pieces, the same pieces of c(t) (in time
    # since each line's start), then the pieces of c(t) after t_end
    n_li = len(li)
    maps = piece_maps(np.concatenate([d, pb.t0 + j * st.h + d - t0s[li], a - t0s[k]]),
                      np.concatenate([dt, dt, t1s[k] - a]))
    nf = st.nfree
    gap = pb.radius + pb.margin
    if n_li:
        bz, bc = maps[:n_li], maps[n_li:2 * n_li]
        # the pieces' Bernstein points from X and from g0 at once
        wo = np.einsum("pab,pbf->paf", bz, np.concatenate([st.free, q0], axis=2)[j])
        c = np.einsum("pab,pb->pa", bc, split[li]) + gap
        n = normal[li]
        nx, ny = n[:, None, 0, None], n[:, None, 1, None]
        x = np.zeros((n_li, 4, rows.n))
        x[..., :nf] = -nx * wo[..., :nf]
        x[..., nf:2 * nf] = -ny * wo[..., :nf]
        if soft is not None:
            x[soft[li], :, -1] = -1.0
        rhs = wo[..., nf] * n[:, None, 0] + wo[..., nf + 1] * n[:, None, 1] - c
        keep = (wo[..., :nf] != 0.0).any(axis=2)  # rows no unknown moves are facts
        if np.isfinite(pb.leash):
            least = (n[:, 0] * pb.position[0] + n[:, 1] * pb.position[1])[:, None] \
                - _leash_reach(pb, st)  # the least n . x of a point within the leash
            keep &= least < c
        rows.append(x[keep], rhs[keep], first=True)
    if len(past):  # at rest at the end point from t_end on
        c = split[past, 0].copy()
        if len(k):
            c[np.isfinite(t1s[past])] = np.einsum("pab,pb->pa", maps[2 * n_li:],
                                                  split[k]).max(axis=1)
        x = np.zeros((len(past), rows.n))
        x[:, nf - 1] = -normal[past, 0]
        x[:, 2 * nf - 1] = -normal[past, 1]
        if soft is not None:
            x[soft[past], -1] = -1.0
        rows.append(x, -(c + gap), first=True)  # a unit normal: every row moves with X


_MOVES = IdentityMemo()


def moves_after(traj: Trajectory, t0: float) -> bool:
    """Does ``traj`` still move after t0 (faster than MOVING)? Remembered
    (``core.memo``): every robot near one robot asks it of the same plan."""
    return _MOVES.get((traj,), (t0,), lambda: _still_moves(traj, t0))


def _still_moves(traj: Trajectory, t0: float) -> bool:
    if traj.t_end <= t0:
        return False
    v = traj.velocities(np.linspace(max(t0, traj.t_start), traj.t_end, 9))
    return bool(np.hypot(v[:, 0], v[:, 1]).max() > MOVING)


_NEAR = IdentityMemo()


def _near_geometry(pb: Problem, st: _Structure, traj: Trajectory) -> tuple:
    """What the range rows owe to the horizon and the robot stayed near
    alone (``core.memo``: every robot near that robot in a round asks it):
    the pieces' segments and maps, the plan's points from X (the horizon's
    Bernstein points, then the end point once per piece of ``traj`` after
    it), the centres they are kept near, how many of them are the end
    point's, and each point's time after t0 (a Bernstein point's k/3 of the
    way along its piece; the end point's the horizon)."""
    t_end = pb.t0 + pb.horizon
    f = st.nfree
    j, d, dt, start = _segments(pb, st.h, traj.breaks)
    # then the pieces of ``traj`` after the horizon, and its end position
    tail = traj.breaks[traj.breaks > t_end]
    after = np.concatenate([[t_end], tail[:-1]]) if len(tail) else tail
    n = len(dt)
    maps = piece_maps(np.concatenate([d, np.zeros(n + len(tail))]),
                      np.concatenate([dt, dt, tail - after]))
    bz = maps[:n]
    w = np.einsum("pab,pbf->paf", bz, st.free[j]).reshape(-1, f)   # (4P, F)
    centre = np.einsum("pab,pbd->pad", maps[n:],
                       locals_at(traj, np.concatenate([start, after]))).reshape(-1, 2)
    tails = 4 * len(tail) + 1
    w_end = np.zeros((tails, f))
    w_end[:, -1] = 1.0
    along = (start - pb.t0)[:, None] + dt[:, None] * (np.arange(4) / 3.0)
    tau = np.concatenate([along.reshape(-1), np.full(tails, pb.horizon)])
    return (j, bz, np.vstack([w, w_end]), np.vstack([centre, traj.end_position[None]]), tails,
            tau)


def holds_at_rest(goal: np.ndarray, slack: float, traj: Trajectory, t0: float, reach: float,
                  keep_reach: bool) -> bool:
    """Would the range rows of ``_near_rows`` (staying near ``traj`` from t0
    on) let a robot that rests within ``slack`` of its goal stay there? The
    same polygon (turned towards the goal), margins and ``keep_reach``
    growth; the robot stayed near is taken anywhere within ``furthest`` of
    its end position, a bound over whole pieces. True only when that is
    sure (``safe_round._rests``)."""
    end = traj.end_position
    spread = furthest(traj, t0, end) + slack
    moves = moves_after(traj, t0)
    rel = np.asarray(goal, float) - end
    e = _towards(rel)
    here = float((e[:, 0] * rel[0] + e[:, 1] * rel[1]).max()) + spread
    margin = Problem.range_margin if moves else Problem.range_margin_rest
    return here <= _reach_bound(reach, margin, here if keep_reach and not moves else None)


def _reach_bound(reach: float, margin: float, here: float | None) -> float:
    """The range polygon's bound: its inner radius, ``margin`` inside the
    reach. With keep_reach (``here``: how far out the robot is now, along
    the polygon's normals) it is grown just enough to hold the robot where
    it is, if it then stays KEEP_EDGE inside the reach: the robot may stay
    (and is never pushed away: a polygon that cannot hold it is not grown)."""
    bound = max(reach - margin, 0.0) * _INNER
    if here is not None and here + KEEP_SLACK <= max(reach - KEEP_EDGE, 0.0) * _INNER:
        bound = max(bound, here + KEEP_SLACK)
    return bound


def furthest(traj: Trajectory, t0: float, point: np.ndarray) -> float:
    """A bound on how far ``traj`` lies from ``point`` from t0 on: per piece
    that ends after t0, |c0 - point| + |c1| d + |c2| d^2 + |c3| d^3 over its
    duration d (the triangle inequality); after its end it rests at its end
    position, which the last piece's bound holds."""
    live = traj.breaks[1:] > t0
    if not live.any():
        return float(np.hypot(*(traj.end_position - point)))
    c = traj.coefs[live]                                       # (P, 4, 2)
    d = np.diff(traj.breaks)[live]
    norms = np.hypot(c[..., 0], c[..., 1])                     # (P, 4)
    norms[:, 0] = np.hypot(c[:, 0, 0] - point[0], c[:, 0, 1] - point[1])
    return float((norms * d[:, None] ** np.arange(4)).sum(axis=1).max())


def _leash_reach(pb: Problem, st: _Structure) -> float:
    """How far from p0 a Bernstein point of an accepted leashed plan can
    lie (docs/safety.md): a row that no point within this can break is
    implied, and left out."""
    return pb.leash + _leash_slack(st)


def _leash_slack(st: _Structure) -> float:
    """How far beyond the leash a Bernstein point of an accepted plan may
    lie: the total row and each moved edge's rows may each be missed by
    ROW_TOLERANCE (an edge's length by ROW_TOLERANCE / _INNER), twice that
    to be sure, and never less than LEASH_SLACK."""
    return max(LEASH_SLACK, 2 * ROW_TOLERANCE * (1 + len(st.length_x) / _INNER))


def _near_rows(rows: _Rows, pb: Problem, st: _Structure, q0: np.ndarray, near: tuple,
               soft: bool) -> None:
    """The plan within radio reach of each robot it must stay near (an
    inscribed polygon around that robot's trajectory), over the horizon and
    at its end point for as long as the other robot still moves."""
    for traj, reach in near:
        moves = moves_after(traj, pb.t0)
        margin = pb.range_margin if moves else pb.range_margin_rest
        j, bz, w, centre, tails, tau = _NEAR.get((traj,), (pb.t0, pb.knots, pb.horizon),
                                                 lambda: _near_geometry(pb, st, traj))
        e, bound = _oriented(pb, traj, centre, reach, margin, moves)
        o = np.einsum("pab,pbd->pad", bz, q0[j]).reshape(-1, 2)
        o = np.vstack([o, np.zeros((tails, 2))])
        rel = o - centre
        need = np.ones((len(w), SIDES), bool)
        if np.isfinite(pb.leash):
            # every Bernstein point of a leashed plan lies within the leash of
            # p0 (docs/safety.md), so a side that no point within it can pass
            # is implied: left out, and never built (most sides are)
            off = pb.position[None, :] - centre
            need = (off[:, None, 0] * e[None, :, 0] + off[:, None, 1] * e[None, :, 1]
                    + _leash_reach(pb, st)) > bound
        point, side = need.nonzero()  # rows by point, then side: each point's polygon together
        ex, ey = e[side, 0], e[side, 1]
        x = np.concatenate([w[point] * ex[:, None], w[point] * ey[:, None]], axis=1)
        rhs = bound - (rel[point, 0] * ex + rel[point, 1] * ey)
        extra = None
        if soft:  # the slack, in full at t0 and down to soft_fade of it at the horizon
            share = 1.0 - (1.0 - pb.soft_fade) * np.minimum(tau[point] / pb.horizon, 1.0)
            extra = {rows.edges: -share}
        rows.add(x, rhs, extra, sides=point)


def _oriented(pb: Problem, traj: Trajectory, centre: np.ndarray, reach: float, margin: float,
              moves: bool) -> tuple[np.ndarray, float]:
    """The range polygon's normals and bound for staying near ``traj``: a
    corner towards the goal (``_towards``), unless that polygon leaves out
    where the robot is now and one with a corner towards the robot does
    not. The inscribed polygon reaches the full radius only at its corners,
    so a robot near the edge of the reach but a few degrees off the goal's
    corner may lie outside the goal's polygon, and then no plan near that
    robot could start (docs/model.md)."""
    start = pb.position - centre[0]  # from where the other robot is at t0
    e = _towards(np.asarray(pb.goal, float) - traj.end_position)
    bound, holds = _polygon(pb, centre, reach, margin, moves, e, start)
    if not holds:
        turned = _towards(start)
        turned_bound, turned_holds = _polygon(pb, centre, reach, margin, moves, turned, start)
        if turned_holds:
            return turned, turned_bound
    return e, bound


def _polygon(pb: Problem, centre: np.ndarray, reach: float, margin: float, moves: bool,
             e: np.ndarray, start: np.ndarray) -> tuple[float, bool]:
    """The bound of the range polygon with normals ``e``, and whether it
    holds ``start``, where the robot is now against where the other robot
    is at t0."""
    here = None
    if pb.keep_reach and not moves:
        off0 = pb.position[None, :] - centre
        here = float((off0[:, None, 0] * e[None, :, 0] + off0[:, None, 1] * e[None, :, 1]).max())
    bound = _reach_bound(reach, margin, here)
    return bound, float((e[:, 0] * start[0] + e[:, 1] * start[1]).max()) <= bound


def solve(pb: Problem) -> Solution:
    return solve_each(pb, (pb.near,))[0]


def solve_each(pb: Problem, options, until_free: bool = False) -> list[Solution]:
    """``solve`` of ``pb`` with ``near`` set to each of ``options`` in turn:
    the rows and cost the options share are built once. With
    ``until_free``, the options after the first feasible one whose range
    rows do not bind are not solved: its plan is then the optimum of the
    rows every option shares, so no option can cost less."""
    m = pb.knots
    st = _structure(m, pb.horizon / m)
    h, nf = st.h, st.nfree
    g0 = initial_points(pb.position, pb.velocity, pb.acceleration, h)
    q0 = np.einsum("jak,kd->jad", st.fixed, g0)  # (M, 4, 2)
    shared: dict[bool, tuple] = {}
    out = []
    for near in options:
        soft_near = pb.soft_near and bool(near)
        soft = soft_near or bool(pb.soft_lines)  # a slack column
        if soft not in shared:
            shared[soft] = _common(pb, st, g0, q0, soft)
        common, H, f = shared[soft]
        rows = common.copy()
        _near_rows(rows, pb, st, q0, near, soft_near)
        A, b = rows.matrix()
        z, fval, status, active, miss = _qp(H, f, A, b, rows.working(), rows.groups)
        excess = float(miss.max()) if z is not None and len(b) else 0.0
        if z is None or excess > ROW_TOLERANCE:
            out.append(Solution(False, None, np.inf, 0.0, len(b), int(status)))
            continue
        # the segments' power coefficients, from the free points and g0
        coefs = np.einsum("maf,fd->mad", st.free, z[:2 * nf].reshape(2, nf).T) + q0
        traj = Trajectory.built(pb.t0 + np.arange(m + 1) * h, coefs)
        binds = bool((active >= common.count()).any())  # the range rows come last
        out.append(Solution(True, traj, float(fval), float(z[-1]) if soft else 0.0, len(b),
                            int(status), binds))
        if until_free and not binds:
            break
    return out


@lru_cache(maxsize=64)
def _fixed(knots: int, h: float, leashed: bool, soft: bool, progress: float, smooth: float):
    """What ``_common`` builds the same for every problem of this shape: the
    speed, acceleration and leash rows over all unknowns (their right-hand
    sides change), the leash total's row, H, and the map (F, 5) that gives
    the cost's linear part on X from (g0, goal, bias)."""
    st = _structure(knots, h)
    nf = st.nfree
    edges = len(st.length_x) if leashed else 0
    nvar = 2 * nf + edges + soft
    limit = np.zeros((len(st.limit_x), nvar))
    limit[:, :2 * nf] = st.limit_x
    leash = total = None
    if leashed:
        p, k = st.length_x.shape[:2]
        leash = np.zeros((p, k, nvar))
        leash[:, :, :2 * nf] = st.length_x
        leash[np.arange(p), :, 2 * nf + np.arange(p)] = -_INNER
        leash = leash.reshape(p * k, nvar)
        total = np.zeros((1, nvar))
        total[0, 2 * nf:2 * nf + p] = 1.0
    hx = np.zeros((nf, nf))
    hx[-1, -1] += 2.0
    hx += 2 * (progress / len(st.pos_w)) * st.pos_gram
    hx += 2 * (smooth / len(st.acc_w)) * st.acc_gram
    H = np.zeros((nvar, nvar))
    H[:nf, :nf] = hx
    H[nf:2 * nf, nf:2 * nf] = hx
    if soft:
        H[-1, -1] = 2 * SOFT_WEIGHT
    H += 1e-9 * np.eye(nvar)
    H[2 * nf:2 * nf + edges, 2 * nf:2 * nf + edges] += 1e-4 * np.eye(edges)  # the lengths have
    # no cost: keep H definite
    # f on X: |P_last - goal|^2, progress times the mean over the position
    # Bernstein points of |p - goal|^2, smooth times the mean over the
    # acceleration points of |a|^2, less bias . (mean position)
    wp, wa = progress / len(st.pos_w), smooth / len(st.acc_w)
    f_goal = -2 * wp * st.pos_sum
    f_goal[-1] -= 2.0
    cost = np.concatenate([2 * wp * np.einsum("pi,pk->ik", st.pos_w, st.pos_g)
                           + 2 * wa * np.einsum("pi,pk->ik", st.acc_w, st.acc_g),
                           f_goal[:, None], -st.pos_sum[:, None] / len(st.pos_w)], axis=1)
    for m in (limit, cost) + ((leash, total) if leashed else ()):
        m.setflags(write=False)
    return limit, leash, total, np.ascontiguousarray(H), cost


def _common(pb: Problem, st: _Structure, g0: np.ndarray, q0: np.ndarray, soft: bool):
    """The rows every option of ``solve_each`` has (limits, leash, lines),
    and the cost (H, f)."""
    nf = st.nfree
    leashed = bool(np.isfinite(pb.leash))
    rows = _Rows(nf, len(st.length_x) if leashed else 0, soft)
    nvar = rows.n
    limit_rows, leash_rows, total, H, cost = _fixed(pb.knots, st.h, leashed, soft,
                                                    float(pb.progress), float(pb.smooth))

    # speed and acceleration within their polygons
    const = np.einsum("rkd,kd->r", st.limit_g, g0)
    limit = np.where(st.limit_speed, pb.max_speed, pb.max_accel)
    rows.append(limit_rows, limit * _INNER - const, first=True, sides=SIDES)
    if leashed:  # the plan's length, bounded by its leash polygon's (module docstring)
        eo = np.einsum("ek,kd->ed", st.edge_g, g0)
        fixed_length = float(np.hypot(eo[~st.moved, 0], eo[~st.moved, 1]).sum())
        rows.append(leash_rows, -_const(eo[st.moved]).reshape(-1), first=True, sides=SIDES)
        rows.append(total, np.array([pb.leash - fixed_length]), first=True)
    _beyond_rows(rows, pb, st, q0)

    # cost: 0.5 z'Hz + f'z
    fx = np.einsum("ik,kd->id", cost, np.concatenate([g0, np.reshape(pb.goal, (1, 2)),
                                                       np.reshape(pb.bias, (1, 2))]))
    f = np.zeros(nvar)
    f[:2 * nf] = fx.T.reshape(-1)
    if soft:
        f[-1] = SOFT_WEIGHT
        slack = np.zeros((1, nvar))
        slack[0, -1] = -1.0  # slack >= 0
        rows.append(slack, np.zeros(1), first=True)
    return rows, H.copy(), f  # DAQP is handed its own copy of the cached H


def _const(o: np.ndarray, centre=_ORIGIN, e: np.ndarray = _NORMALS) -> np.ndarray:
    """n_k . (o - centre) for points o (P, 2): (P, K)."""
    rel = o - centre
    return rel[:, None, 0] * e[None, :, 0] + rel[:, None, 1] * e[None, :, 1]


def _qp(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray, start: np.ndarray,
        groups):
    """min 0.5 z'Hz + f'z subject to A z <= b, by DAQP: (z or None, value,
    status, the rows active at z, A z - b).

    DAQP first sees only the rows ``start`` marks (``solve_each`` marks all
    but the range polygons' sides, most of which never bind: an answer
    without the speed and acceleration rows breaks some of them in nearly
    every problem, and a pass costs more than those rows); the rows the
    answer breaks are added (all of them when they are few, else per
    polygon the side broken most) and the problem solved again, until none
    is broken (``groups()`` gives each row's polygon; it is called only
    then). H is positive definite, so that answer is the one optimum of the
    whole problem; and if a subset of the rows is infeasible, so is the
    whole."""
    import daqp

    work = start.copy()
    low = np.full(len(b), -1e30)
    active = np.zeros(0, dtype=np.int64)  # rows binding at the last answer: DAQP starts from them
    passes = 0
    group = None
    while True:
        passes += 1
        if passes > LAZY_PASSES:
            work[:] = True  # then every row at once
        idx = work.nonzero()[0]
        sense = np.zeros(len(idx), dtype=np.int32)
        sense[idx.searchsorted(active)] = 1
        part = len(idx) < len(b)  # else DAQP gets A and b themselves, not copies
        z, fval, status, info = daqp.solve(H, f, A[idx] if part else A, b[idx] if part else b,
                                           low[:len(idx)], sense)
        z = np.asarray(z, dtype=float)
        if status < 1 or not np.isfinite(z).all():
            return None, np.inf, status, None, None
        active = idx[np.asarray(info["lam"]) != 0.0]
        miss = np.einsum("ij,j->i", A, z) - b
        broken = ((miss > LAZY_SLACK) & ~work).nonzero()[0]
        if not len(broken):
            return z, fval, status, active, miss
        # of a polygon's sides, the one a point is furthest beyond: the next
        # pass may add its neighbour, but not all sixteen at once
        if len(broken) <= FEW_BROKEN:
            work[broken] = True  # a pass costs more than the rows: take them all
            continue
        if group is None:
            group = groups()  # (_Rows.groups) needed only here: seldom built
        order = broken[np.lexsort((-miss[broken], group[broken]))]
        g = group[order]  # sorted: each polygon's rows together, the furthest first
        first = np.concatenate(([True], g[1:] != g[:-1])).nonzero()[0]
        work[order[first]] = True
