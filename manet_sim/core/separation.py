"""Time-varying separating lines between two committed trajectories.

Two robots that both hold the same pair of committed trajectories (A of
robot a, B of robot b) compute, from those alone, the same family of lines:
on each interval of the union of A's and B's breakpoints, a unit normal n
and a split c(t) (a cubic), such that

    n . A(t) - r_a >= c(t) + g_a(t)   and   c(t) - g_b(t) >= n . B(t) + r_b

with g_a, g_b >= threshold / 2 each robot's part of the slack. Robot a then
keeps any new plan x_a with n . x_a(t) >= c(t) + r_a + margin, robot b any x_b with
n . x_b(t) <= c(t) - r_b - margin: the two new plans are at least
r_a + r_b + 2 margin apart at every instant, whatever either robot chose,
and a robot that keeps its committed trajectory still satisfies the other's
line. The normal comes from the point of the convex hull of the relative
trajectory's Bernstein points nearest the origin, so the committed pair
always satisfies its own lines (the relative curve lies in that hull).

The slack is halved unless the pair moves in file (``share``): when both
committed plans carry their robots the same way along n, the one behind
gets up to ``0.5 + share`` of the slack beyond threshold, so a robot
following another can keep its speed (docs/safety.md, Liveness).

Both robots must compute bit-identical lines: the pair is always handled in
one order (``canonical``), and the arithmetic avoids BLAS (``core.bezier``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .bezier import bernstein, closest_many, closest_to_origin, piece_maps
from .memo import IdentityMemo
from .trajectory import Trajectory

MAX_SPLITS = 5  # halvings of an interval whose hull comes too close
FILE_MOTION = 0.25  # m both robots of a pair must move the same way along n for the whole share


class Line(NamedTuple):
    """Robot a's side on [t0, t1): n . x(t) >= c(t) + r_a, with c given by its
    power coefficients in t - t0 (t1 may be inf: then c is constant)."""

    t0: float
    t1: float
    normal: np.ndarray   # (2,)
    split: np.ndarray    # (4,) power coefficients of c(t)


class Family:
    """A robot's lines against one neighbour in order of ``t0``, kept as the
    arrays the QP's rows are built from; it iterates, indexes and counts as
    a sequence of ``Line``. Shared: callers must not change it."""

    __slots__ = ("t0", "t1", "normal", "split")

    def __init__(self, t0: np.ndarray, t1: np.ndarray, normal: np.ndarray, split: np.ndarray):
        self.t0, self.t1, self.normal, self.split = t0, t1, normal, split

    @classmethod
    def of(cls, lines) -> "Family":
        """The family of a sequence of ``Line`` (or a family itself)."""
        if isinstance(lines, Family):
            return lines
        lines = list(lines)
        return cls(np.array([ln.t0 for ln in lines], float), np.array([ln.t1 for ln in lines], float),
                   np.array([ln.normal for ln in lines], float).reshape(-1, 2),
                   np.array([ln.split for ln in lines], float).reshape(-1, 4))

    def __len__(self) -> int:
        return len(self.t0)

    def __getitem__(self, k: int) -> Line:
        return Line(float(self.t0[k]), float(self.t1[k]), self.normal[k], self.split[k])

    def __iter__(self):
        return (self[k] for k in range(len(self.t0)))


def locals_at(traj: Trajectory, ts: np.ndarray) -> np.ndarray:
    """The power coefficients (4, 2) of ``traj`` on the piece starting at each time in ``ts``: (P, 4, 2) power
    coefficients of ``traj`` in time since each t (rest outside it)."""
    return _locals_many([traj], [np.asarray(ts, float)])


def _locals_many(trajs: list[Trajectory], ts_list: list[np.ndarray]) -> np.ndarray:
    """``locals_at`` of each trajectory at its own times, stacked in order:
    the same arithmetic per point, so the same bits, with the array work
    done once for all."""
    d_parts, c_parts = [], []
    for traj, ts in zip(trajs, ts_list):
        i = np.minimum(np.maximum(traj.breaks.searchsorted(ts, side="right") - 1, 0),
                       len(traj.coefs) - 1)
        d_parts.append(ts - traj.breaks[i])
        c_parts.append(traj.coefs[i])
    counts = [len(x) for x in ts_list]
    ts, d, c = np.concatenate(ts_list), np.concatenate(d_parts)[:, None], np.concatenate(c_parts)
    out = np.zeros((len(ts), 4, 2))
    out[:, 0] = c[:, 0] + d * (c[:, 1] + d * (c[:, 2] + d * c[:, 3]))
    out[:, 1] = c[:, 1] + d * (2 * c[:, 2] + 3 * d * c[:, 3])
    out[:, 2] = c[:, 2] + 3 * d * c[:, 3]
    out[:, 3] = c[:, 3]
    before = ts < np.array([tr.t_start for tr in trajs]).repeat(counts)
    after = ts >= np.array([tr.t_end for tr in trajs]).repeat(counts)
    out[before | after] = 0.0
    if before.any():
        out[before, 0] = np.array([tr.coefs[0, 0] for tr in trajs]).repeat(counts, axis=0)[before]
    if after.any():
        out[after, 0] = np.array([tr.end_position for tr in trajs]).repeat(counts, axis=0)[after]
    return out


def grid(a: Trajectory, b: Trajectory, start: float) -> list[float]:
    """Breakpoints of a and b after ``start``, with ``start`` first."""
    ts = np.concatenate([a.breaks, b.breaks])
    return [float(start)] + sorted_unique(ts[ts > start]).tolist()


def sorted_unique(ts: np.ndarray) -> np.ndarray:
    """``np.unique`` of a float array, without its overhead."""
    ts = np.sort(ts)
    if len(ts) < 2:
        return ts
    keep = np.empty(len(ts), bool)
    keep[0] = True
    np.not_equal(ts[1:], ts[:-1], out=keep[1:])
    return ts[keep]


def behind_share(move_a: np.ndarray, move_b: np.ndarray, share: float) -> np.ndarray:
    """b's part of a line's slack beyond threshold (numbers or arrays), given how far each
    committed plan moves along the line's normal n (from a's side towards
    a) between the start of the lines and its rest: a half, plus up to
    ``share`` when both move along +n (b follows a), minus up to ``share``
    when both move along -n (a follows b); the full amount once both move
    ``FILE_MOTION``."""
    ahead = np.minimum(np.minimum(move_a, move_b) * (1.0 / FILE_MOTION), 1.0)
    behind = np.minimum(np.minimum(-move_a, -move_b) * (1.0 / FILE_MOTION), 1.0)
    return 0.5 + share * (np.maximum(ahead, 0.0) - np.maximum(behind, 0.0))


def _split(pa: np.ndarray, pb: np.ndarray, r_a, r_b, threshold, w) -> np.ndarray:
    """c of a line from n . A and n . B (power coefficients, last axis):
    b keeps threshold / 2 plus w of the slack beyond threshold, a the rest.
    The other arguments are numbers, or arrays of one per line."""
    wc = w[..., None] if isinstance(w, np.ndarray) else w
    out = (1.0 - wc) * pb + wc * pa
    out[..., 0] += (1.0 - w) * r_b - w * r_a + threshold * (0.5 - w)
    return out


_MEMO = IdentityMemo()


def lines(a: Trajectory, b: Trajectory, r_a: float, r_b: float, start: float,
          threshold: float, needed_from: float = -np.inf, share: float = 0.0) -> Family | None:
    """``_lines``, remembered (``core.memo``): the two robots of a pair ask
    for the same lines from the same two committed trajectories. Callers
    must not change the family returned."""
    found = _sides((a, b, r_a, r_b, start, threshold, needed_from, share))
    return None if found is None else found[0]


def _sides(request: tuple) -> tuple[Family, Family] | None:
    """The lines of ``request`` (the arguments of ``lines``) for a, and the
    same lines turned to b's side, remembered."""
    a, b, *key = request
    return _MEMO.get((a, b), tuple(key), lambda: _lines_many([request])[0])


def prefetch(requests: list[tuple]) -> None:
    """Work out at once the lines of every request (the arguments of
    ``lines``) not yet remembered, and remember them: a robot asks for the
    lines against all its neighbours in one round, and one batch of array
    work costs about what one pair does. The answers are those ``lines``
    gives, bit for bit."""
    todo, seen = [], set()
    for rq in requests:
        a, b, *key = rq
        full = (id(a), id(b), *key)
        if full not in seen and not _MEMO.known((a, b), tuple(key)):
            seen.add(full)
            todo.append(rq)
    if len(todo) > 1:
        for rq, found in zip(todo, _lines_many(todo)):  # as _sides would remember them
            _MEMO.put(rq[:2], tuple(rq[2:]), found)


def _lines(a: Trajectory, b: Trajectory, r_a: float, r_b: float, start: float,
           threshold: float, needed_from: float = -np.inf, share: float = 0.0) -> Family | None:
    """Robot a's lines against robot b from ``start`` on, or None when on
    some interval the committed pair comes closer than r_a + r_b + threshold
    even after MAX_SPLITS halvings (then neither robot may switch).
    Intervals that end by ``needed_from`` are past for the caller: skipped
    (the grid, and so every later line, is the same whatever it is).

    Every interval of the grid is first taken whole, all at once; only one
    whose hull comes too close is halved, on its own. The arithmetic does not
    depend on ``needed_from``, so both robots of a pair get the same bits."""
    found = _lines_many([(a, b, r_a, r_b, start, threshold, needed_from, share)])[0]
    return None if found is None else found[0]


def _lines_many(requests: list[tuple]) -> list[tuple[Family, Family] | None]:
    """``_lines`` of each request (its arguments), and the same lines turned
    to b's side (``canonical``), with the array work of all of them done at
    once: each number comes from the same operations on the same operands as
    alone (elementwise, and einsum sums in a fixed order), so the lines do
    not depend on what else is in the batch."""
    grids = [np.array(grid(a, b, start)) for a, b, _, _, start, _, _, _ in requests]
    counts = [len(ts) for ts in grids]
    both = _locals_many([rq[0] for rq in requests] + [rq[1] for rq in requests], grids + grids)
    la, lb = both[:len(both) // 2], both[len(both) // 2:]
    ts = np.concatenate(grids) if len(grids) > 1 else grids[0]
    last = np.cumsum(counts) - 1  # each request's last point: at rest from then on
    ends = np.append(ts[1:], np.inf)
    ends[last] = np.inf
    whole = np.ones(len(ts), bool)
    whole[last] = False
    rel = la - lb
    pts = np.einsum("pab,pbd->pad", piece_maps(np.zeros(len(ts) - len(grids)),
                                               ends[whole] - ts[whole]), rel[whole])
    z = np.empty((len(ts), 2))
    z[whole] = closest_many(pts)
    z[last] = rel[last, 0]
    dist = np.hypot(z[:, 0], z[:, 1])
    # per line: the request's radii, threshold and share
    ra, rb, th, sh = (np.array([rq[k] for rq in requests]).repeat(counts) for k in (2, 3, 5, 7))
    need = ra + rb + th
    n = z / np.where(dist >= need, dist, 1.0)[:, None]
    pa = la[:, :, 0] * n[:, None, 0] + la[:, :, 1] * n[:, None, 1]
    pb = lb[:, :, 0] * n[:, None, 0] + lb[:, :, 1] * n[:, None, 1]
    # how far each plan moves along each interval's normal, from the lines' start to rest
    first_rows = last - np.array(counts) + 1
    move_a = la[last, 0].repeat(counts, axis=0) - la[first_rows, 0].repeat(counts, axis=0)
    move_b = lb[last, 0].repeat(counts, axis=0) - lb[first_rows, 0].repeat(counts, axis=0)
    w = behind_share(move_a[:, 0] * n[:, 0] + move_a[:, 1] * n[:, 1],
                     move_b[:, 0] * n[:, 0] + move_b[:, 1] * n[:, 1], sh)
    split = _split(pa, pb, ra, rb, th, w)
    split[last, 1:] = 0.0
    found: list[tuple[Family, Family] | None] = []
    first = 0
    separate = dist >= need
    n_b, split_b = -n, -split
    as_lists = None  # ts, ends, dist and need as lists, made once if some interval is halved
    for (a, b, r_a, r_b, _, threshold, needed_from, share), stop in zip(requests, last.tolist()):
        if not separate[stop]:
            found.append(None)
        else:
            rows = slice(first, stop + 1)
            keep = ends[rows] > needed_from
            if separate[rows][keep].all():  # as a rule: every interval taken whole
                sel = keep.nonzero()[0] + first
                t0s, t1s = ts[sel], ends[sel]
                found.append((Family(t0s, t1s, n[sel], split[sel]),
                              Family(t0s, t1s, n_b[sel], split_b[sel])))
            else:
                if as_lists is None:
                    as_lists = ts.tolist(), ends.tolist(), dist.tolist(), need.tolist()
                found.append(_assemble(a, b, r_a, r_b, *as_lists, n, split, n_b, split_b,
                                       first, stop, needed_from,
                                       (move_a[first], move_b[first], share, threshold)))
        first = stop + 1
    return found


def _assemble(a, b, r_a, r_b, ts, ends, dist, need, n, split, n_b, split_b, first: int,
              stop: int, needed_from: float, moves: tuple) -> tuple[Family, Family] | None:
    """One request's lines from the batch's rows first..stop (``ts``,
    ``ends``, ``dist`` and ``need`` as lists) when some interval must be
    halved, for a and for b: b's side of a's line n . x >= c + r_a is
    n . x <= c - r_b, that is (-n) . x >= (-c) + r_b, the same form with the
    normal and split negated (``n_b``, ``split_b``). ``moves`` is what
    ``_halved`` needs for the split (``behind_share``). The caller has
    checked that the last interval (at rest) separates."""
    out: list[Line] = []
    out_b: list[Line] = []
    for k in range(first, stop + 1):
        if ends[k] <= needed_from:
            continue
        if dist[k] >= need[k]:
            out.append(Line(ts[k], ends[k], n[k], split[k]))
            out_b.append(Line(ts[k], ends[k], n_b[k], split_b[k]))
            continue
        halves = _halved(a, b, r_a, r_b, need[k], ts[k], ends[k], *moves)
        if halves is None:
            return None
        out += halves
        out_b += [Line(ln.t0, ln.t1, -ln.normal, -ln.split) for ln in halves]
    out.sort(key=lambda ln: ln.t0)
    out_b.sort(key=lambda ln: ln.t0)
    return Family.of(out), Family.of(out_b)


def _halved(a: Trajectory, b: Trajectory, r_a: float, r_b: float, need: float,
            t0: float, t1: float, move_a: np.ndarray, move_b: np.ndarray, share: float,
            threshold: float) -> list[Line] | None:
    """The lines of an interval whose hull comes too close, halving it up
    to MAX_SPLITS times; None if that is not enough. ``move_a`` and
    ``move_b``: how far each plan moves from the lines' start to rest."""
    out = []
    stack = [(0.5 * (t0 + t1), t1, 1), (t0, 0.5 * (t0 + t1), 1)]
    while stack:
        u0, u1, depth = stack.pop()
        la, lb = locals_at(a, np.array([u0]))[0], locals_at(b, np.array([u0]))[0]
        rel = la - lb
        z = closest_to_origin(bernstein(rel, 0.0, u1 - u0))
        dist = float(np.hypot(z[0], z[1]))
        if dist < need:
            if depth >= MAX_SPLITS:
                return None
            mid = 0.5 * (u0 + u1)
            stack += [(mid, u1, depth + 1), (u0, mid, depth + 1)]
            continue
        n = z / dist
        w = float(behind_share(move_a[0] * n[0] + move_a[1] * n[1],
                               move_b[0] * n[0] + move_b[1] * n[1], share))
        out.append(Line(u0, u1, n, _split(la[:, 0] * n[0] + la[:, 1] * n[1],
                                          lb[:, 0] * n[0] + lb[:, 1] * n[1],
                                          r_a, r_b, threshold, w)))
    return out


def canonical(me: int, other: int, own: Trajectory, theirs: Trajectory, r_me: float,
              r_other: float, start: float, threshold: float,
              needed_from: float = -np.inf, share: float = 0.0) -> Family | None:
    """``lines`` for robot ``me`` against ``other``, always computed with the
    lower index first so that both robots get the same numbers, then turned
    to ``me``'s side."""
    found = _sides(canonical_request(me, other, own, theirs, r_me, r_other, start, threshold,
                                     needed_from, share))
    if found is None:
        return None
    return found[0] if me < other else found[1]


def canonical_request(me: int, other: int, own: Trajectory, theirs: Trajectory, r_me: float,
                      r_other: float, start: float, threshold: float,
                      needed_from: float = -np.inf, share: float = 0.0) -> tuple:
    """The arguments of ``lines`` that ``canonical`` asks for (for ``prefetch``)."""
    if me < other:
        return (own, theirs, r_me, r_other, start, threshold, needed_from, share)
    return (theirs, own, r_other, r_me, start, threshold, needed_from, share)
