"""The `direct` mover: the time-optimal straight line from rest to rest.

Under |v| <= u_max and |a| <= a_max the fastest way from one point to
another, starting and ending at rest, is the straight line with full
acceleration, a cruise at u_max when there is room for one, and full braking
(a bang-coast-bang profile). It ignores every other robot and the radio, so
its travel time is the lower bound for any planner on the same scenario.
"""

from __future__ import annotations

import math

import numpy as np

from .trajectory import Trajectory, resting


def direct_travel_time(distance: float, max_speed: float, max_accel: float) -> float:
    """Shortest time to cover ``distance`` from rest to rest."""
    if distance <= 0:
        return 0.0
    if distance >= max_speed**2 / max_accel:
        return distance / max_speed + max_speed / max_accel
    return 2.0 * math.sqrt(distance / max_accel)


def direct_trajectory(start, goal, max_speed: float, max_accel: float, t0: float = 0.0) -> Trajectory:
    """The time-optimal rest-to-rest straight line from start (at t0) to goal."""
    start = np.asarray(start, dtype=float)
    delta = np.asarray(goal, dtype=float) - start
    distance = float(np.hypot(*delta))
    if distance == 0.0:
        return resting(start, t0)
    e = delta / distance
    u, a = max_speed, max_accel
    if distance >= u * u / a:
        t_acc = u / a
        d_acc = 0.5 * u * t_acc
        t_cruise = (distance - 2 * d_acc) / u
        v_peak = u
    else:
        t_acc = math.sqrt(distance / a)
        d_acc = 0.5 * distance
        t_cruise = 0.0
        v_peak = a * t_acc
    # each phase as (duration, s0, v0, a) along the line
    phases = [(t_acc, 0.0, 0.0, a)]
    if t_cruise > 0:
        phases.append((t_cruise, d_acc, v_peak, 0.0))
    phases.append((t_acc, distance - d_acc, v_peak, -a))
    breaks = [t0]
    coefs = np.zeros((len(phases), 4, 2))
    for k, (duration, s0, v0, acc) in enumerate(phases):
        coefs[k, 0] = start + s0 * e
        coefs[k, 1] = v0 * e
        coefs[k, 2] = 0.5 * acc * e
        breaks.append(breaks[-1] + duration)
    traj = Trajectory(np.array(breaks), coefs)
    # Land exactly on the goal: rounding would otherwise leave it a hair off.
    coefs[-1, 0] += np.asarray(goal, dtype=float) - traj.end_state()[0]
    return Trajectory(traj.breaks, coefs)


def braking_trajectory(position, velocity, max_accel: float, t0: float) -> Trajectory:
    """Brake along the current heading at ``max_accel`` until at rest."""
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    speed = float(np.hypot(*v))
    stop = t0 + speed / max_accel
    if not stop > t0:  # at rest, or so slow that the stop is not a moment later
        return resting(p, t0)
    coefs = np.zeros((1, 4, 2))
    coefs[0, 0] = p
    coefs[0, 1] = v
    coefs[0, 2] = -0.5 * max_accel * v / speed
    return Trajectory(np.array([t0, stop]), coefs)
