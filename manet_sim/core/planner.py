"""The receding-horizon problem P_n(t_k) of the paper's §5.2 and its solver.

A problem object, a solve function, a result object. The trajectory over
[t0, t0 + Tp] is a cubic B-spline with ``knots`` equal segments
(``core.bspline``); its first three control points are fixed by the current
position, velocity and acceleration, so continuity needs no equality
constraints and the unknowns are the M remaining control points. The cost is
the paper's |p(t0 + Tp) - goal|^2 plus two small terms:

* a penalty on the terminal velocity and acceleration
  (``terminal_weights``), which makes the problem well posed once the goal is
  within reach, so the robot comes to rest on it instead of passing through;
* the mean of |p(t) - goal|^2 over the horizon (``progress_weight``). With
  the terminal cost alone, "wait now, move later" costs the same as "move
  now" whenever the goal is in reach by the end of the horizon, and a
  receding-horizon robot that always picks the former never arrives.

Constraints, all inequalities:

* speed |v| <= u_max at every sample time;
* acceleration |a| <= a_max at every breakpoint (acceleration is affine on
  each segment, so its largest norm on a segment is at an end: the
  breakpoints check it exactly);
* distance >= R_n + R_i to each higher-priority neighbour's predicted
  trajectory and <= min(Rbar_n, Rbar_j) to the access robot's, at every
  sample time.

SciPy's SLSQP solves it with analytic Jacobians, vectorised over the sample
times, warm-started from the previous plan. A neighbour's constraint is kept
only at the sample times where it could bind: where even the robot's full
speed from its current position cannot bring it within reach of the bound
(``|q(t) - p0| - u_max (t - t0)`` clear of the minimum distance, say), the
constraint cannot be active and is left out, which changes nothing but the
solver's work. Samples are ``samples`` per
segment; every bound is tightened by a small margin (``Margins``) and the
solution is then checked on a grid ``check`` times finer than the samples:
``violation`` is the largest excess found there (m, m/s or m/s^2), and a
solution whose violation exceeds ``tolerance`` is reported as failed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from .bspline import initial_points, to_trajectory, weights
from .trajectory import Trajectory


@dataclass(frozen=True)
class Margins:
    """How much tighter than the true bounds the samples are held."""

    speed: float = 1e-3       # relative
    accel: float = 1e-3       # relative
    collision: float = 0.01   # m added to R_n + R_i
    comm: float = 0.02        # m taken off min(Rbar_n, Rbar_j)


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
    avoid: tuple = ()       # ((Trajectory, minimum distance), ...)
    stay_near: tuple = ()   # ((Trajectory, maximum distance), ...)
    samples: int = 8        # per segment
    check: int = 4          # the dense check is this many times finer
    margins: Margins = field(default_factory=Margins)
    terminal_weights: tuple = (0.01, 0.001)  # s^2 on |v(T)|^2, s^4 on |a(T)|^2
    progress_weight: float = 0.5  # on the mean of |p(t) - goal|^2 over the horizon
    tolerance: float = 1e-4
    max_iterations: int = 60


@dataclass(frozen=True, eq=False)
class Solution:
    trajectory: Trajectory
    control: np.ndarray
    ok: bool
    iterations: int
    violation: float
    cost: float
    message: str
    seconds: float


class _Compiled:
    """The problem's numbers laid out for vectorised evaluation."""

    def __init__(self, pb: Problem, per_segment: int):
        m = pb.knots
        w = weights(m, pb.horizon, per_segment)
        self.m = m
        self.h = pb.horizon / m
        self.tau = w.tau
        fixed = initial_points(pb.position, pb.velocity, pb.acceleration, self.h)
        self.fixed = fixed
        self.wp, self.wv, self.wa = w.pos[:, 3:], w.vel[:, 3:], w.acc[:, 3:]
        self.p0 = w.pos[:, :3] @ fixed
        self.v0 = w.vel[:, :3] @ fixed
        self.a0 = w.acc[:, :3] @ fixed
        # Samples after t0 only: at t0 the state is given, and a constraint
        # that no unknown can move only confuses the solver.
        self.later = np.arange(1, len(w.tau))
        self.brk = np.arange(per_segment, len(w.tau), per_segment)  # breakpoints after t0
        self._x = self._states = None
        times = pb.t0 + w.tau
        self.avoid = [(traj.sample(times)[0], d) for traj, d in pb.avoid]
        self.near = [(traj.sample(times)[0], d) for traj, d in pb.stay_near]

    def states(self, x: np.ndarray):
        """Positions, velocities, accelerations at the samples for unknowns x
        (the solver asks for cost, constraints and Jacobian at one x in turn,
        so the last result is kept)."""
        if self._x is not None and np.array_equal(x, self._x):
            return self._states
        X = x.reshape(self.m, 2)
        self._x = x.copy()
        self._states = (self.p0 + self.wp @ X, self.v0 + self.wv @ X, self.a0 + self.wa @ X)
        return self._states


def _jac(w: np.ndarray, d: np.ndarray, scale: float) -> np.ndarray:
    """Rows d/dX of scale * |d_s|^2 where d_s = w_s @ X + const."""
    return (scale * 2.0) * (w[:, :, None] * d[:, None, :]).reshape(len(w), -1)


def solve(pb: Problem, warm: Trajectory | None = None) -> Solution:
    """Solve P_n(t0); ``warm``, when given, is the previous plan (its part
    beyond t0 seeds the solver)."""
    started = time.perf_counter()
    c = _Compiled(pb, pb.samples)
    goal = np.asarray(pb.goal, dtype=float)
    wv_t, wa_t = pb.terminal_weights
    mg = pb.margins
    u2 = (pb.max_speed * (1 - mg.speed)) ** 2
    a2 = (pb.max_accel * (1 - mg.accel)) ** 2
    later = c.later
    reach = pb.max_speed * c.tau[later]  # how far the robot can get by each sample
    start = np.asarray(pb.position, dtype=float)
    avoid, near = [], []
    for q, d in c.avoid:
        q = q[later]
        live = np.linalg.norm(q - start, axis=1) - reach < d + mg.collision + 1e-6
        if live.any():
            avoid.append((live, q[live], (d + mg.collision) ** 2))
    for q, d in c.near:
        q = q[later]
        bound = max(d - mg.comm, 0.0)
        live = np.linalg.norm(q - start, axis=1) + reach > bound - 1e-6
        if live.any():
            near.append((live, q[live], bound ** 2))
    wa_b, wv_l, wp_l = c.wa[c.brk], c.wv[later], c.wp[later]
    # SLSQP behaves best when the cost is of the order of the constraints
    reach = pb.max_speed * pb.horizon
    scale = 1.0 / max(reach * reach, 1e-9)

    wg = pb.progress_weight / len(later)

    def cost(x):
        p, v, a = c.states(x)
        e, vt, at = p[-1] - goal, v[-1], a[-1]
        el = p[later] - goal
        f = e @ e + wv_t * (vt @ vt) + wa_t * (at @ at) + wg * (el * el).sum()
        g = 2 * (np.outer(c.wp[-1], e) + wv_t * np.outer(c.wv[-1], vt)
                 + wa_t * np.outer(c.wa[-1], at) + wg * (wp_l.T @ el))
        return f * scale, g.ravel() * scale

    def constraints(x):
        p, v, a = c.states(x)
        p, v, ab = p[later], v[later], a[c.brk]
        parts = [u2 - (v * v).sum(1), a2 - (ab * ab).sum(1)]
        for live, q, d2 in avoid:
            diff = p[live] - q
            parts.append((diff * diff).sum(1) - d2)
        for live, q, d2 in near:
            diff = p[live] - q
            parts.append(d2 - (diff * diff).sum(1))
        return np.concatenate(parts)

    def constraints_jac(x):
        p, v, a = c.states(x)
        p = p[later]
        parts = [_jac(wv_l, v[later], -1.0), _jac(wa_b, a[c.brk], -1.0)]
        for live, q, _ in avoid:
            parts.append(_jac(wp_l[live], p[live] - q, 1.0))
        for live, q, _ in near:
            parts.append(_jac(wp_l[live], p[live] - q, -1.0))
        return np.vstack(parts)

    x0 = _initial_guess(pb, c, warm)
    res = minimize(cost, x0, jac=True, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": constraints, "jac": constraints_jac}],
                   options={"maxiter": pb.max_iterations, "ftol": 1e-7})
    x = res.x if np.all(np.isfinite(res.x)) else x0
    control = np.vstack([c.fixed, x.reshape(c.m, 2)])
    traj = to_trajectory(control, pb.t0, pb.horizon)
    violation = check(pb, traj)
    return Solution(traj, control, bool(violation <= pb.tolerance), int(res.nit), violation,
                    float(cost(x)[0]) / scale, str(res.message), time.perf_counter() - started)


def _initial_guess(pb: Problem, c: _Compiled, warm: Trajectory | None) -> np.ndarray:
    """Free control points that best fit the warm plan (or, without one, the
    current motion continued at constant velocity), by least squares."""
    times = pb.t0 + c.tau
    if warm is not None and warm.t_end > pb.t0:
        target = warm.sample(times)[0]
    else:
        target = np.asarray(pb.position) + np.outer(c.tau, pb.velocity)
    x, *_ = np.linalg.lstsq(c.wp, target - c.p0, rcond=None)
    return x.ravel()


def check(pb: Problem, traj: Trajectory) -> float:
    """The largest excess over any true bound on a dense grid (0 if none)."""
    c = _Compiled(pb, pb.samples * pb.check)
    times = pb.t0 + c.tau
    p, v, a = traj.sample(times)
    worst = [np.linalg.norm(v, axis=1).max() - pb.max_speed,
             np.linalg.norm(a, axis=1).max() - pb.max_accel]
    for q, d in c.avoid:
        worst.append(d - np.linalg.norm(p - q, axis=1).min())
    for q, d in c.near:
        worst.append(np.linalg.norm(p - q, axis=1).max() - d)
    return max(0.0, float(max(worst)))
