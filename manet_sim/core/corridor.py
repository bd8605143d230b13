"""P_n(t_k) for the `safe` profile as a quadratic programme.

The plan is a uniform cubic B-spline over [t0, t0 + Tp] with ``knots``
segments that starts in the robot's committed state at t0 and ends at rest
(its last three control points coincide), so every plan is a committed
trajectory that is safe to follow to the end. Every constraint is linear in
the free control points and exact over whole intervals (Bernstein points,
``core.bezier``), never sampled:

* speed and acceleration within inscribed polygons of the limit discs;
* the plan no longer than ``leash`` (its control polygon's length, which
  bounds the curve's, so that from any moment on the rest of the plan stays
  within ``leash`` of where the robot is; ``docs/safety.md`` says why);
* on its side of each separating line (``core.separation``) with ``margin``;
* within the radio reach of the robot it must stay near, inside an
  inscribed polygon (hard, or with one slack variable when ``soft_near``).

The cost is the paper's |p(t0 + Tp) - goal|^2 plus ``progress`` times the
mean squared distance to the goal over the horizon (so that moving now beats
moving later) and a small ``smooth`` term on the accelerations; ``bias``
adds a linear pull of the whole plan in a direction (the right-hand rule).

DAQP (a dual active-set solver in C) solves it; the solution is then checked
against every row, so a plan is accepted only if it meets them all.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .bezier import mul, piece_map, polygon_normals
from .bspline import BASIS, initial_points
from .trajectory import Trajectory

SIDES = 16          # of the polygons inscribed in the speed, acceleration and range discs
ROW_TOLERANCE = 1e-5  # m (or m/s, m/s^2): what a solution may miss a row by; DAQP meets rows to
                      # about 1e-6, and the margins of docs/safety.md are 100 times this
SOFT_WEIGHT = 1e4   # on the squared range slack of the relaxed form
_NORMALS = polygon_normals(SIDES)
_INNER = float(np.cos(np.pi / SIDES))
_ORIGIN = np.zeros(2)


def _towards(direction: np.ndarray) -> np.ndarray:
    """The range polygon's normals, turned so that a corner (where the
    polygon reaches the full radius) points along ``direction``: from the
    robot to stay near towards the goal, the way the plan wants to go."""
    norm = float(np.hypot(direction[0], direction[1]))
    if norm < 1e-9:
        return _NORMALS
    angles = np.arctan2(direction[1], direction[0]) + 2 * np.pi * (np.arange(SIDES) + 0.5) / SIDES
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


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
    lines: tuple = ()          # tuple of tuple[Line, ...]: one family per robot kept clear of
    near: tuple = ()           # ((Trajectory, reach m), ...): stay within reach of these
    soft_near: bool = False
    margin: float = 1e-3       # m, kept from every separating line
    range_margin: float = 0.02  # m, taken off the radio reach
    progress: float = 0.5
    smooth: float = 0.01
    bias: np.ndarray = field(default_factory=lambda: np.zeros(2))


@dataclass(frozen=True, eq=False)
class Solution:
    ok: bool
    trajectory: Trajectory | None
    cost: float
    slack: float      # m beyond the radio reach (relaxed form), 0 when hard
    rows: int
    status: int


class _Rows:
    """Collects linear rows over z = (X_x, X_y, edge lengths, slack): the
    free control points, ``edges`` bounds on the lengths of the plan's
    control-polygon edges (the leash), and the range slack if ``slack``."""

    def __init__(self, nfree: int, edges: int, slack: bool):
        self.f = nfree
        self.edges = edges
        self.slack = slack
        self.n = 2 * nfree + edges + slack
        self.blocks: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []

    def _polygon(self, w: np.ndarray, o: np.ndarray, centre,
                 e: np.ndarray = _NORMALS) -> tuple[np.ndarray, np.ndarray]:
        """Rows (P, K, n) of n_k . (w @ X + o - centre) and their constant
        parts, for the polygon with outward normals e (K, 2)."""
        x_rows = _polygon_x(w, e)
        rows = np.zeros(x_rows.shape[:2] + (self.n,))
        rows[:, :, :2 * self.f] = x_rows
        return rows, _const(o, centre, e)

    def within(self, w: np.ndarray, o: np.ndarray, centre: np.ndarray, radius,
               soft: bool = False, normals: np.ndarray = _NORMALS) -> None:
        """Points w @ X + o (w: (P, F), o: (P, 2)) inside the inscribed polygon
        of radius ``radius`` around ``centre`` ((2,) or (P, 2))."""
        if len(w) == 0:
            return
        rows, const = self._polygon(w, o, centre, normals)
        if soft:
            rows[:, :, -1] = -1.0
        p, k = const.shape
        rhs = np.asarray(radius, dtype=float)[..., None] * _INNER - const
        self._add(rows.reshape(p * k, -1), np.broadcast_to(rhs, (p, k)).reshape(-1))

    def lengths(self, x_rows: np.ndarray, o: np.ndarray, total: float) -> None:
        """Edges (E of them: ``x_rows`` the free-point part of their polygon
        rows, o their fixed parts) each no longer than its length variable,
        and the lengths summing to at most ``total``."""
        p, k = x_rows.shape[:2]
        rows = np.zeros((p, k, self.n))
        rows[:, :, :2 * self.f] = x_rows
        for i in range(p):
            rows[i, :, 2 * self.f + i] = -_INNER
        self._add(rows.reshape(p * k, -1), (-_const(o)).reshape(-1), keep_all=True)
        row = np.zeros((1, self.n))
        row[0, 2 * self.f:2 * self.f + p] = 1.0
        self._add(row, np.array([total]), keep_all=True)

    def beyond(self, w: np.ndarray, o: np.ndarray, normal: np.ndarray, bound: np.ndarray) -> None:
        """normal . (w @ X + o) >= bound, for each point."""
        rows = np.zeros((len(w), self.n))
        rows[:, :self.f] = -normal[0] * w
        rows[:, self.f:2 * self.f] = -normal[1] * w
        self._add(rows, -(bound - (o[:, 0] * normal[0] + o[:, 1] * normal[1])))

    def block(self, rows_x: np.ndarray, rhs: np.ndarray) -> None:
        """Rows given on the free points only (already without the all-zero
        ones), padded with zeros for the other unknowns."""
        rows = np.zeros((len(rows_x), self.n))
        rows[:, :2 * self.f] = rows_x
        self.blocks.append(rows)
        self.rhs.append(rhs)

    def _add(self, rows: np.ndarray, rhs: np.ndarray, keep_all: bool = False) -> None:
        if not keep_all:  # rows no unknown moves are facts, not constraints
            keep = np.any(rows != 0.0, axis=1)
            rows, rhs = rows[keep], rhs[keep]
        self.blocks.append(rows)
        self.rhs.append(rhs)

    def matrix(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.blocks:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.ascontiguousarray(np.vstack(self.blocks)), np.concatenate(self.rhs)


@dataclass(frozen=True, eq=False)
class _Structure:
    """What a problem's rows and cost owe to its knots and segment length
    alone, computed once: the maps of the free points, the speed and
    acceleration rows on them, and the parts of the cost and of the leash
    that do not depend on the start state. Every number is made by the same
    operations as when built per problem, so the QP is the same bit for bit."""

    h: float
    nfree: int
    basis: np.ndarray
    free_maps: tuple      # Q_j (4, F) per segment
    vel: np.ndarray
    acc: np.ndarray
    limit_rows: tuple     # per segment: (speed rows, keep, accel rows, keep), X part only
    bz0: np.ndarray
    pos_w: np.ndarray
    pos_sum: np.ndarray
    pos_gram: np.ndarray
    acc_w: np.ndarray
    acc_gram: np.ndarray
    inner: np.ndarray
    moved: np.ndarray
    length_rows: np.ndarray  # (E, K, 2F) X part of the edge-length rows


def _polygon_x(w: np.ndarray, e: np.ndarray = _NORMALS) -> np.ndarray:
    """n_k . (w @ X) as rows (P, K, 2F) over the free points X."""
    p, k, f = len(w), len(e), w.shape[1]
    rows = np.zeros((p, k, 2 * f))
    rows[:, :, :f] = w[:, None, :] * e[None, :, 0, None]
    rows[:, :, f:] = w[:, None, :] * e[None, :, 1, None]
    return rows


def _const(o: np.ndarray, centre=_ORIGIN, e: np.ndarray = _NORMALS) -> np.ndarray:
    """The constant parts n_k . (o - centre) of _Rows._polygon's rows."""
    rel = o - centre
    return rel[:, None, 0] * e[None, :, 0] + rel[:, None, 1] * e[None, :, 1]


@lru_cache(maxsize=64)
def _structure(knots: int, h: float) -> _Structure:
    m = knots
    nfree = m - 2
    g = np.zeros((m + 3, nfree))
    for i in range(3, m):
        g[i, i - 3] = 1.0
    g[m:, nfree - 1] = 1.0
    scale = np.array([1.0, 1 / h, 1 / h ** 2, 1 / h ** 3])[:, None]
    basis = scale * BASIS
    free = tuple(mul(basis, g[j:j + 4]) for j in range(m))
    vel = np.array([[0.0, 1, 0, 0], [0, 1, h, 0], [0, 1, 2 * h, 3 * h * h]])
    acc = np.array([[0.0, 0, 2, 0], [0, 0, 2, 6 * h]])
    limit_rows = []
    for q in free:
        out = []
        for w in (mul(vel, q), mul(acc, q)):
            rows = _polygon_x(w).reshape(len(w) * SIDES, -1)
            keep = np.any(rows != 0.0, axis=1)
            out += [rows[keep], keep]
        limit_rows.append(tuple(out))
    bz0 = piece_map(0.0, h)
    pos_w = np.vstack([mul(bz0, q) for q in free])
    acc_w = np.vstack([mul(acc, q) for q in free])
    inner = np.arange(len(pos_w) - 1)
    inner = inner[inner % 4 != 3]
    ew = pos_w[inner + 1] - pos_w[inner]
    moved = np.any(ew != 0.0, axis=1)
    return _Structure(h, nfree, basis, free, vel, acc, tuple(limit_rows), bz0, pos_w,
                      pos_w.sum(0), np.einsum("pi,pj->ij", pos_w, pos_w), acc_w,
                      np.einsum("pi,pj->ij", acc_w, acc_w), inner, moved,
                      _polygon_x(ew[moved]))


def _pieces(pb: Problem, h: float, t_start: float, t_end: float):
    """The parts of [t_start, t_end) within each of the plan's segments:
    (segment, offset in it, duration)."""
    out = []
    for j in range(pb.knots):
        s0, s1 = pb.t0 + j * h, pb.t0 + (j + 1) * h
        a, b = max(s0, t_start), min(s1, t_end)
        if b > a + 1e-12:
            out.append((j, a - s0, b - a))
    return out


def _traj_points(traj: Trajectory, t_start: float, dt: float) -> np.ndarray:
    """Bernstein points (4, 2) of ``traj`` on [t_start, t_start + dt], which
    must lie within one of its segments (or in its rest before or after)."""
    from .separation import _local
    return mul(piece_map(0.0, dt), _local(traj, t_start))


def solve(pb: Problem) -> Solution:
    import daqp

    m = pb.knots
    st = _structure(m, pb.horizon / m)
    h, nf = st.h, st.nfree
    g0 = np.zeros((m + 3, 2))
    g0[:3] = initial_points(pb.position, pb.velocity, pb.acceleration, h)
    maps = [(q, mul(st.basis, g0[j:j + 4])) for j, q in enumerate(st.free_maps)]
    t_end = pb.t0 + pb.horizon
    soft = pb.soft_near and bool(pb.near)
    leashed = bool(np.isfinite(pb.leash))
    rows = _Rows(nf, len(st.length_rows) if leashed else 0, soft)
    nvar = rows.n
    e_end = np.zeros((1, nf))
    e_end[0, -1] = 1.0
    zero2 = np.zeros((1, 2))

    # speed (velocity Bernstein points, degree 2) and acceleration (segment ends)
    acc_o = []
    for (vel_rows, vel_keep, acc_rows, acc_keep), (_, q0) in zip(st.limit_rows, maps):
        for x_rows, keep, o, limit in ((vel_rows, vel_keep, mul(st.vel, q0), pb.max_speed),
                                       (acc_rows, acc_keep, mul(st.acc, q0), pb.max_accel)):
            rhs = np.asarray(limit, dtype=float)[..., None] * _INNER - _const(o)
            rows.block(x_rows, rhs.reshape(-1)[keep])
        acc_o.append(o)
    pos_w = st.pos_w
    pos_o = np.vstack([mul(st.bz0, q0) for _, q0 in maps])
    if leashed:  # the plan's length, bounded by its control polygon's: docs/safety.md
        eo = pos_o[st.inner + 1] - pos_o[st.inner]
        fixed_length = float(np.hypot(eo[~st.moved, 0], eo[~st.moved, 1]).sum())
        rows.lengths(st.length_rows, eo[st.moved], pb.leash - fixed_length)

    # separating lines
    for family in pb.lines:
        for ln in family:
            lo, hi = max(ln.t0, pb.t0), ln.t1
            if hi <= lo:
                continue
            for j, d, dt in _pieces(pb, h, lo, min(hi, t_end)):
                q, q0 = maps[j]
                bz = piece_map(d, dt)
                c = mul(piece_map(pb.t0 + j * h + d - ln.t0, dt), ln.split)
                rows.beyond(mul(bz, q), mul(bz, q0), ln.normal, c + pb.radius + pb.margin)
            if hi > t_end:  # at rest at the end point from t_end on
                a = max(lo, t_end)
                c = ln.split[:1] if hi == np.inf else mul(piece_map(a - ln.t0, hi - a), ln.split)
                c = np.array([c.max()])
                rows.beyond(e_end, zero2, ln.normal, c + pb.radius + pb.margin)

    # staying near (the access robot, or a relay)
    for traj, reach in pb.near:
        bound = max(reach - pb.range_margin, 0.0)
        normals = _towards(np.asarray(pb.goal, float) - traj.end_state()[0])
        cuts = [b for b in traj.breaks.tolist() if pb.t0 < b < t_end] + [t_end]
        t = pb.t0
        for cut in cuts:
            for j, d, dt in _pieces(pb, h, t, cut):
                q, q0 = maps[j]
                bz = piece_map(d, dt)
                rows.within(mul(bz, q), mul(bz, q0), _traj_points(traj, pb.t0 + j * h + d, dt),
                            bound, soft=soft, normals=normals)
            t = cut
        tail = [b for b in traj.breaks.tolist() if b > t_end] + [np.inf]
        t = t_end
        for cut in tail:
            if cut == np.inf:
                centre = traj.end_state()[0][None]
            else:
                centre = _traj_points(traj, t, cut - t)
            rows.within(np.repeat(e_end, len(centre), 0), np.zeros((len(centre), 2)), centre,
                        bound, soft=soft, normals=normals)
            t = cut

    # cost: 0.5 z'Hz + f'z over z = (X_x, X_y[, slack])
    goal = np.asarray(pb.goal, float)
    hx = np.zeros((nf, nf))
    fx = np.zeros((nf, 2))
    hx[-1, -1] += 2.0
    fx[-1] += -2.0 * goal
    npts = len(pos_w)
    wp = pb.progress / npts
    hx += 2 * wp * st.pos_gram
    fx += 2 * wp * np.einsum("pi,pd->id", pos_w, pos_o - goal)
    acc_w = st.acc_w
    acc_o = np.vstack(acc_o)
    ws = pb.smooth / len(acc_w)
    hx += 2 * ws * st.acc_gram
    fx += 2 * ws * np.einsum("pi,pd->id", acc_w, acc_o)
    fx -= np.asarray(pb.bias, float)[None, :] * st.pos_sum[:, None] / npts
    H = np.zeros((nvar, nvar))
    H[:nf, :nf] = hx
    H[nf:2 * nf, nf:2 * nf] = hx
    f = np.zeros(nvar)
    f[:nf], f[nf:2 * nf] = fx[:, 0], fx[:, 1]
    if soft:
        H[-1, -1] = 2 * SOFT_WEIGHT
        f[-1] = SOFT_WEIGHT
        rows._add(np.eye(nvar)[-1:] * -1.0, np.zeros(1))  # slack >= 0
    H += 1e-9 * np.eye(nvar)
    lo, hi = 2 * nf, 2 * nf + rows.edges
    H[lo:hi, lo:hi] += 1e-4 * np.eye(hi - lo)  # the lengths have no cost: keep H definite
    A, b = rows.matrix()
    bl = np.full(len(b), -1e30)
    sense = np.zeros(len(b), dtype=np.int32)
    z, fval, status, _info = daqp.solve(np.ascontiguousarray(H), f, A, b, bl, sense)
    z = np.asarray(z, dtype=float)
    if status < 1 or not np.all(np.isfinite(z)):
        return Solution(False, None, np.inf, 0.0, len(b), int(status))
    excess = float((np.einsum("ij,j->i", A, z) - b).max()) if len(b) else 0.0
    if excess > ROW_TOLERANCE:
        return Solution(False, None, np.inf, 0.0, len(b), int(status))
    X = np.stack([z[:nf], z[nf:2 * nf]], axis=1)
    control = np.zeros((pb.knots + 3, 2))
    control[:3] = initial_points(pb.position, pb.velocity, pb.acceleration, h)
    control[3:pb.knots] = X[:-1]
    control[pb.knots:] = X[-1]
    traj = _to_trajectory(control, pb.t0, h)
    slack = float(z[-1]) if soft else 0.0
    return Solution(True, traj, float(fval), slack, len(b), int(status))


def _to_trajectory(control: np.ndarray, t0: float, h: float) -> Trajectory:
    """The B-spline as a piecewise cubic (no BLAS)."""
    m = len(control) - 3
    scale = np.array([1.0, 1 / h, 1 / h ** 2, 1 / h ** 3])[:, None]
    coefs = np.stack([mul(BASIS, control[j:j + 4]) for j in range(m)]) * scale
    return Trajectory(t0 + np.arange(m + 1) * h, coefs)
