"""The receding-horizon problem P_n(t_k) of the paper's §5.2 and its solver,
for the `paper` and `tuned` profiles (the `safe` one is ``core.corridor``).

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
  receding-horizon robot that always picks the former never arrives;
* a look-ahead term on the cost-to-go (``lookahead`` = seconds, weight,
  zone): from p(T) the robot is imagined heading straight for its goal at
  full speed while each neighbour it avoids carries on at its predicted
  velocity, and any approach closer than R_n + R_i + zone within that time
  is penalised. The paper's cost-to-go ignores what lies between p(T) and
  the goal; without this term a robot that meets a higher-priority one on
  a converging course tends to run alongside it on the wrong side (the
  cheapest end point within the horizon) instead of passing behind it
  (docs/additions.md measures what it changes);
* an optional courtesy term (``courtesy``, ``courtesy_cost`` = weight,
  zone; the scenario key ``planner.courtesy_weight`` is 0, off, by
  default): for each sensed robot ranked after this one, the mean squared
  intrusion into R_n + R_i + zone around its prediction. Algorithm 3 lets
  a robot ignore the robots ranked after it, and with bounded acceleration
  a lower-priority robot cannot always get out of the way; the term keeps a
  berth where it is cheap and never forbids a path. It makes crossings
  tighter, though, and crashes during them collide more often (docs/faults.md).

Constraints, all inequalities:

* speed |v| <= u_max at every sample time;
* acceleration |a| <= a_max at every breakpoint (acceleration is affine on
  each segment, so its largest norm on a segment is at an end: the
  breakpoints check it exactly);
* distance >= R_n + R_i to each higher-priority neighbour's predicted
  trajectory and <= min(Rbar_n, Rbar_j) to the access robot's, at every
  sample time.

A robot setting off from rest (its first plan) may pick its initial
acceleration freely (``free_acceleration``): a double integrator's
acceleration is its input, and nothing before the mission fixes it.

SciPy's SLSQP solves it with analytic Jacobians, vectorised over the sample
times, warm-started from the previous plan (carried on at its final velocity
past its end); with neighbours to avoid it also starts once from a straight
run at the goal and keeps the better result, since the warm start alone
tends to keep a robot in whatever local optimum it was in. A neighbour's
constraint is kept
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
    comm: float = 0.02   # m taken off min(Rbar_n, Rbar_j)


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
    courtesy: tuple = ()    # ((Trajectory, minimum distance), ...): kept clear of softly
    samples: int = 8        # per segment
    check: int = 4          # the dense check is this many times finer
    margins: Margins = field(default_factory=Margins)
    terminal_weights: tuple = (0.01, 0.001)  # s^2 on |v(T)|^2, s^4 on |a(T)|^2
    progress_weight: float = 0.5  # on the mean of |p(t) - goal|^2 over the horizon
    free_acceleration: bool = False  # the initial acceleration is free (a start from rest)
    soft_near: bool = False  # stay_near as a steep penalty instead of constraints (relaxed)
    tolerance: float = 1e-4
    max_iterations: int = 60
    lookahead: tuple = (2.0, 100.0, 0.3)  # (seconds, weight, zone m): see the module doc
    courtesy_cost: tuple = (10.0, 0.3)  # (weight, zone m): see the module doc
    sidestep: bool = True  # extra starts stepping aside of a head-on neighbour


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
        self.h = pb.horizon / m
        self.tau = w.tau
        self.free = pb.free_acceleration
        acc0 = np.zeros(2) if self.free else pb.acceleration
        fixed = initial_points(pb.position, pb.velocity, acc0, self.h)
        self.fixed = fixed
        self.wp, self.wv, self.wa = w.pos[:, 3:], w.vel[:, 3:], w.acc[:, 3:]
        if self.free:
            # the initial acceleration a0 becomes one more unknown "point":
            # C_0..C_2 move with a0 by (h^2/3, -h^2/6, h^2/3)
            self.a0_weights = np.array([1 / 3, -1 / 6, 1 / 3]) * self.h ** 2
            self.wp, self.wv, self.wa = (np.hstack([(full[:, :3] @ self.a0_weights)[:, None], free])
                                         for full, free in ((w.pos, self.wp), (w.vel, self.wv),
                                                            (w.acc, self.wa)))
        self.m = self.wp.shape[1]  # unknown points (each with x and y)
        self.p0 = w.pos[:, :3] @ fixed
        self.v0 = w.vel[:, :3] @ fixed
        self.a0 = w.acc[:, :3] @ fixed
        # Samples after t0 only: at t0 the state is given, and a constraint
        # that no unknown can move only confuses the solver (the acceleration
        # at t0 is checked too when it is free).
        self.later = np.arange(1, len(w.tau))
        first_brk = 0 if self.free else per_segment
        self.brk = np.arange(first_brk, len(w.tau), per_segment)
        self._x = self._states = None
        times = pb.t0 + w.tau
        self.avoid = [(traj.positions(times), d) for traj, d in pb.avoid]
        self.near = [(traj.positions(times), d) for traj, d in pb.stay_near]
        self.courtesy = [(traj.positions(times), d) for traj, d in pb.courtesy]
        t_end = pb.t0 + pb.horizon
        self.avoid_end = []
        for traj, d in pb.avoid:
            t_in = min(t_end, np.nextafter(traj.t_end, -np.inf))
            qp, qv, _ = traj.state(t_in)
            self.avoid_end.append((qp + qv * (t_end - t_in), qv, d))

    def control(self, x: np.ndarray) -> np.ndarray:
        """All M + 3 control points for unknowns x."""
        X = x.reshape(self.m, 2)
        if self.free:
            return np.vstack([self.fixed + np.outer(self.a0_weights, X[0]), X[1:]])
        return np.vstack([self.fixed, X])

    def states(self, x: np.ndarray):
        """Positions, velocities, accelerations at the samples for unknowns x
        (the solver asks for cost, constraints and Jacobian at one x in turn,
        so the last result is kept)."""
        if self._x is not None and (x == self._x).all():
            return self._states
        X = x.reshape(self.m, 2)
        self._x = x.copy()
        self._states = (self.p0 + self.wp @ X, self.v0 + self.wv @ X, self.a0 + self.wa @ X)
        return self._states


RELAXED_WEIGHT = 1000.0  # on the mean squared excess over the range, in the relaxed form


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
    soft = []  # (q, bound): the relaxed form, a penalty on the excess
    for q, d in c.near:
        q = q[later]
        bound = max(d - mg.comm, 0.0)
        live = np.linalg.norm(q - start, axis=1) + reach > bound - 1e-6
        if pb.soft_near:
            soft.append((q, bound))
        elif live.any():
            near.append((live, q[live], bound ** 2))
    w_soft = RELAXED_WEIGHT / len(later)
    w_kind, kind_zone = pb.courtesy_cost
    w_kind /= len(later)
    kind = []  # (q, distance) at the samples where it could be reached
    for q, d in c.courtesy:
        q = q[later]
        if (np.linalg.norm(q - start, axis=1) - reach < d + kind_zone).any():
            kind.append((q, d + kind_zone))
    wa_b, wv_l, wp_l = c.wa[c.brk], c.wv[later], c.wp[later]
    # SLSQP behaves best when the cost is of the order of the constraints
    reach = pb.max_speed * pb.horizon
    scale = 1.0 / max(reach * reach, 1e-9)

    wg = pb.progress_weight / len(later)
    wp_T, wv_T, wa_T = c.wp[-1][:, None], wv_t * c.wv[-1][:, None], wa_t * c.wa[-1][:, None]
    wp_lT = wp_l.T

    ahead, w_ahead, zone = pb.lookahead
    steps = np.linspace(0.0, ahead, 9)[1:] if w_ahead > 0 else np.zeros(0)
    w_ahead /= max(len(steps), 1)
    u = pb.max_speed

    def cost(x):
        p, v, a = c.states(x)
        e, vt, at = p[-1] - goal, v[-1], a[-1]
        el = p[later] - goal
        f = e @ e + wv_t * (vt @ vt) + wa_t * (at @ at) + wg * (el * el).sum()
        g = 2 * (wp_T * e + wv_T * vt + wa_T * at + wg * (wp_lT @ el))
        for terms, weight, side in ((soft, w_soft, 1.0), (kind, w_kind, -1.0)):
            for q, bound in terms:
                df, dg = hinge(p[later] - q, bound, weight, side)
                f += df
                g += dg
        f_ahead, g_ahead = look_ahead(p[-1])
        return (f + f_ahead) * scale, (g + wp_T * g_ahead).ravel() * scale

    def hinge(diff, bound, weight, side):
        """weight * sum of the squared excess of the distance over ``bound``
        (``side`` 1: beyond it, the relaxed range; -1: within it, the
        courtesy), and its gradient."""
        dist = np.sqrt((diff * diff).sum(1))
        excess = np.maximum(side * (dist - bound), 0.0)
        grad = wp_lT @ (diff * (2 * weight * side * excess / np.maximum(dist, 1e-12))[:, None])
        return weight * (excess * excess).sum(), grad

    def look_ahead(p_end):
        """The look-ahead cost-to-go: from p(T) head straight for the goal
        while each avoided neighbour carries on; penalise coming close."""
        f, g = 0.0, np.zeros(2)
        if not (len(steps) and c.avoid_end):
            return f, g
        gap = goal - p_end
        dist_g = max(float(np.hypot(*gap)), 1e-9)
        head = gap / dist_g
        dhead = -(np.eye(2) - np.outer(head, head)) / dist_g
        for qp, qv, d in c.avoid_end:
            rel = (p_end - qp)[None, :] + np.outer(steps, u * head - qv)
            dist = np.sqrt((rel * rel).sum(1))
            intrusion = np.maximum(d + zone - dist, 0.0)
            if not intrusion.any():
                continue
            f += w_ahead * (intrusion * intrusion).sum()
            grad_rel = (-2 * w_ahead * intrusion / np.maximum(dist, 1e-12))[:, None] * rel
            g = g + grad_rel.sum(0) + (u * (grad_rel * steps[:, None]).sum(0)) @ dhead
        return f, g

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

    starts = [_initial_guess(pb, c, warm)]
    second = bool(pb.avoid) and warm is not None
    fallbacks = [lambda: _initial_guess(pb, c, None),
                 lambda: _initial_guess(pb, c, None, toward_goal=True)]
    if pb.avoid and pb.sidestep:  # a head-on meeting is a saddle for SLSQP: step aside
        fallbacks += [lambda: _sidestep(pb, c, +1.0), lambda: _sidestep(pb, c, -1.0)]
    best = None
    iterations = 0
    def keeps_clear(x) -> bool:
        """The plan does not end on a course into a neighbour (look-ahead)."""
        return look_ahead(c.states(x)[0][-1])[0] == 0.0

    while starts:
        x0 = starts.pop(0)
        res = minimize(cost, x0, jac=True, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": constraints, "jac": constraints_jac}],
                       options={"maxiter": pb.max_iterations, "ftol": 1e-6})
        iterations += int(res.nit)
        x = res.x if np.all(np.isfinite(res.x)) else x0
        control = c.control(x)
        traj = to_trajectory(control, pb.t0, pb.horizon)
        violation = check(pb, traj)
        found = (violation > pb.tolerance, float(cost(x)[0]) / scale, violation, traj, control,
                 str(res.message))
        if best is None or found[:2] < best[:2]:
            best = found
        if second:
            second = False
            if not keeps_clear(x):  # a neighbour shaped this plan: try the other side too
                starts.append(_initial_guess(pb, c, None, toward_goal=True))
        if not starts and best[0] and fallbacks:  # nothing feasible yet: try cold starts
            starts.append(fallbacks.pop(0)())
    failed, value, violation, traj, control, message = best
    return Solution(traj, control, not failed, iterations, violation, value, message,
                    time.perf_counter() - started)


def _initial_guess(pb: Problem, c: _Compiled, warm: Trajectory | None,
                   toward_goal: bool = False) -> np.ndarray:
    """Free control points that best fit, by least squares, the warm plan (or,
    without one, the current motion continued at constant velocity, or with
    ``toward_goal`` a straight run at the goal at full speed)."""
    times = pb.t0 + c.tau
    if toward_goal:
        gap = np.asarray(pb.goal, dtype=float) - pb.position
        dist = float(np.hypot(*gap))
        heading = gap / dist if dist > 0 else np.zeros(2)
        target = pb.position + np.outer(np.minimum(c.tau * pb.max_speed, dist), heading)
    elif warm is not None and warm.t_end > pb.t0:
        # the warm plan, carried on at its final velocity past its end
        target = warm.positions(np.minimum(times, warm.t_end))
        p_end, v_end, _ = warm.end_state_moving()
        beyond = times > warm.t_end
        target[beyond] = p_end + np.outer(times[beyond] - warm.t_end, v_end)
    else:
        target = np.asarray(pb.position) + np.outer(c.tau, pb.velocity)
    x, *_ = np.linalg.lstsq(c.wp, target - c.p0, rcond=None)
    return x.ravel()


def _sidestep(pb: Problem, c: _Compiled, side: float) -> np.ndarray:
    """A start that brakes and steps sideways off the line to the nearest
    robot to avoid, by its clearance (``side`` +1: to the left of that line,
    -1: to the right). A robot that meets another exactly head-on sees no
    gradient to either side; this gives the solver one."""
    p = np.asarray(pb.position, dtype=float)
    near = min(pb.avoid, key=lambda qd: float(np.hypot(*(qd[0].state(pb.t0)[0] - p))))
    rel = near[0].state(pb.t0)[0] - p
    dist = float(np.hypot(*rel))
    rel = rel / dist if dist > 0 else np.array([1.0, 0.0])
    perp = side * np.array([-rel[1], rel[0]])
    reach = np.minimum(0.5 * pb.max_speed * c.tau, 2.0 * near[1])
    target = p + np.outer(reach, perp) + np.outer(np.minimum(c.tau, 0.5), pb.velocity) * 0.5
    x, *_ = np.linalg.lstsq(c.wp, target - c.p0, rcond=None)
    return x.ravel()


def check(pb: Problem, traj: Trajectory) -> float:
    """The largest excess over any true bound on a dense grid (0 if none);
    in the relaxed form (``soft_near``) the range is not a bound."""
    c = _Compiled(pb, pb.samples * pb.check)
    times = pb.t0 + c.tau
    p, v, a = traj.sample(times)
    worst = [np.linalg.norm(v, axis=1).max() - pb.max_speed,
             np.linalg.norm(a, axis=1).max() - pb.max_accel]
    for q, d in c.avoid:
        worst.append(d - np.linalg.norm(p - q, axis=1).min())
    if not pb.soft_near:
        for q, d in c.near:
            worst.append(np.linalg.norm(p - q, axis=1).max() - d)
    return max(0.0, float(max(worst)))
