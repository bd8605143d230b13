"""Metrics: pure functions from a Trace to numbers (SPEC §3).

Time fractions are measured on the trace's sample grid: a sample at t_k
stands for the interval [t_k, t_k+1), and a percentage over [0, T] is the
share of the samples with t_k < T (the sample at t = 0 alone when T = 0).
Arrival times are refined between samples by linear interpolation of the
distance to the goal.
"""

from __future__ import annotations

import dataclasses
import hashlib
import struct

import networkx as nx
import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .checks import layer_stretch, unit_disk_graph, unit_disk_graphs
from .trace import NO_ACCESS, NO_LAYER, Trace

LIMIT_SLACK = 1e-4  # relative slack on speeds and accelerations: the planner's check tolerance


def arrival_times(trace: Trace) -> list[float | None]:
    """Per robot: the first time from which it stays within goal_tolerance of
    its goal until the end of the trace; None if it is not there at the end."""
    dist = np.linalg.norm(trace.pos - trace.goal[None], axis=2)  # (K, N)
    tol = trace.goal_tolerance
    out: list[float | None] = []
    for i in range(dist.shape[1]):
        d = dist[:, i]
        outside = np.flatnonzero(d > tol)
        if len(outside) == 0:
            out.append(float(trace.t[0]))
        elif outside[-1] == len(d) - 1:
            out.append(None)
        else:
            k = int(outside[-1])
            frac = (d[k] - tol) / (d[k] - d[k + 1])
            out.append(float(trace.t[k] + frac * (trace.t[k + 1] - trace.t[k])))
    return out


def travel_time(arrivals: list[float | None]) -> float | None:
    """When the last robot has arrived; None if any never does."""
    if any(a is None for a in arrivals):
        return None
    return max(arrivals)


def window(trace: Trace, t_end: float) -> np.ndarray:
    """Indices of the samples that stand for [0, t_end]."""
    idx = np.flatnonzero(trace.t < t_end)
    return idx if len(idx) else np.array([0])


def disconnected(trace: Trace, samples: np.ndarray | None = None) -> np.ndarray:
    """(K', N) bool: robot has no path to the leader in the unit-disk graph of
    the true positions (edges where distance <= min(Rbar_i, Rbar_j)).

    All samples at once: one ``scipy.sparse.csgraph`` call labels the
    components of the K' N nodes of ``checks.unit_disk_graphs``.
    ``disconnected_reference`` is the per-sample networkx version the tests
    compare it with; ``benchmarks/metrics_speed.py`` times both."""
    samples = np.arange(len(trace.t)) if samples is None else np.asarray(samples)
    n = len(trace.ids)
    k_n = len(samples)
    graph = unit_disk_graphs(trace, samples)
    _, label = connected_components(graph, directed=False)
    label = label.reshape(k_n, n)
    leader = trace.leader[samples].astype(np.intp)
    rows = np.arange(k_n)
    out = label != label[rows, leader][:, None]
    out[~trace.alive[samples][rows, leader]] = True
    return out


def disconnected_reference(trace: Trace, samples: np.ndarray | None = None) -> np.ndarray:
    """``disconnected`` computed with networkx, one graph per sample."""
    samples = np.arange(len(trace.t)) if samples is None else samples
    n = len(trace.ids)
    out = np.zeros((len(samples), n), dtype=bool)
    for row, k in enumerate(samples):
        leader = int(trace.leader[k])
        if not trace.alive[k, leader]:
            out[row] = True
            continue
        reached = nx.node_connected_component(unit_disk_graph(trace, k), leader)
        out[row] = [i not in reached for i in range(n)]
    return out


def broken_chains(trace: Trace, samples: np.ndarray | None = None) -> np.ndarray | None:
    """(K', N) bool: the robot's own access chain does not lead to the leader
    through live robots only.

    None when the trace holds no routing state at all.
    """
    samples = np.arange(len(trace.t)) if samples is None else samples
    if np.all(trace.layer[samples] == NO_LAYER):
        return None
    alive = trace.alive[samples]
    access = np.where(alive, trace.access[samples], NO_ACCESS)  # a dead robot relays nothing
    leader = trace.leader[samples][:, None]
    k_n, n = access.shape
    rows = np.arange(k_n)[:, None]
    cur = np.broadcast_to(np.arange(n), (k_n, n)).copy()
    for _ in range(n):
        moving = (cur != leader) & (cur != NO_ACCESS)
        if not moving.any():
            break
        nxt = access[rows, np.where(cur == NO_ACCESS, 0, cur)]
        cur = np.where(moving, nxt, cur)
    leader_up = alive[np.arange(k_n), leader[:, 0]][:, None]
    return (cur != leader) | ~leader_up


def failure_pct(failed: np.ndarray, leader: np.ndarray,
                alive: np.ndarray | None = None) -> tuple[float | None, list[float | None]]:
    """Mean and per-robot percentage of the samples a robot was failed, not
    counting the samples in which it was itself the leader or was down."""
    n = failed.shape[1]
    counted = leader[:, None] != np.arange(n)[None]
    if alive is not None:
        counted &= alive
    per: list[float | None] = []
    for i in range(n):
        m = counted[:, i]
        per.append(float(100.0 * failed[m, i].mean()) if m.any() else None)
    vals = [p for p in per if p is not None]
    return (float(np.mean(vals)) if vals else None), per


def proximity(trace: Trace) -> tuple[float | None, tuple[int, int] | None, float | None, set]:
    """Smallest distance between two robots over the trace (value, pair of
    indices, time) and the set of index pairs that ever came closer than
    R_i + R_j."""
    n = len(trace.ids)
    if n < 2:
        return None, None, None, set()
    best, best_pair, best_t = np.inf, None, None
    collided: set = set()
    reach = 2 * float(trace.radius.max())
    for k in range(len(trace.t)):
        p = trace.pos[k]
        tree = cKDTree(p)
        d, j = tree.query(p, k=2)
        i = int(np.argmin(d[:, 1]))
        if d[i, 1] < best:
            best, best_pair, best_t = float(d[i, 1]), tuple(sorted((i, int(j[i, 1])))), float(trace.t[k])
        pairs = tree.query_pairs(reach, output_type="ndarray")
        if len(pairs):
            a, b = pairs[:, 0], pairs[:, 1]
            close = np.linalg.norm(p[a] - p[b], axis=1) < trace.radius[a] + trace.radius[b]
            collided.update(map(tuple, pairs[close].tolist()))
    return best, best_pair, best_t, collided


def _r(x: float | None, digits: int = 6) -> float | None:
    return None if x is None else round(float(x), digits)


_DOUBLE = struct.Struct("<d").pack
_HEAD = struct.Struct("<dq").pack


def _payload(value, out: list, seen: dict) -> None:
    """Append one payload field's bytes to ``out``, exactly (floats by their
    bits); ``seen`` keeps each trajectory's bytes by id (PLANs are sent
    again; the trace holds every trajectory, so no id is reused meanwhile)."""
    kind = type(value)
    if kind is float:  # the common fields first: the same bytes as below
        out.append(_DOUBLE(value))
    elif kind is int or kind is str or value is None:
        out.append(repr(value).encode())
    elif hasattr(value, "breaks") and hasattr(value, "coefs"):  # a Trajectory
        found = seen.get(id(value))
        if found is None:
            found = seen[id(value)] = (np.ascontiguousarray(value.breaks, dtype="<f8").tobytes()
                                       + np.ascontiguousarray(value.coefs, dtype="<f8").tobytes())
        out.append(found)
    elif isinstance(value, (tuple, list)):
        out.append(b"(")
        for v in value:
            _payload(v, out, seen)
        out.append(b")")
    elif isinstance(value, float):
        out.append(_DOUBLE(value))
    else:
        out.append(repr(value).encode())
    out.append(b"|")


def _hash_log(trace: Trace, payloads: bool) -> str:
    """SHA-256 of the message log. The bytes of each broadcast are joined
    first and hashed at once (the same digest as hashing them one by one);
    a message sent more than once is turned into bytes once."""
    h = hashlib.sha256()
    names: dict[type, tuple[str, ...]] = {}
    seen: dict[int, bytes] = {}
    done: dict[int, bytes] = {}  # by message id: the trace holds every message
    for t, src, message, receivers, delays, lost in trace.messages.items():
        body = done.get(id(message))
        if body is None:
            out = [message.KIND.encode()]
            if payloads:
                fields = names.get(type(message))
                if fields is None:
                    fields = names[type(message)] = tuple(
                        f.name for f in dataclasses.fields(message))
                for name in fields:
                    _payload(getattr(message, name), out, seen)
            body = done[id(message)] = b"".join(out)
        n = len(receivers)
        if np.ndim(delays) == 0:  # one delay for all: the same sum, once
            arrivals = _DOUBLE(float(t) + float(delays)) * n
        else:
            arrivals = (t + np.asarray(delays, dtype=float)).astype("<f8").tobytes()
        h.update(b"".join((
            _HEAD(t, src), body,
            np.asarray(receivers, dtype="<i8").tobytes(),
            arrivals,
            np.zeros(n, bool).tobytes() if lost is None else np.asarray(lost, bool).tobytes())))
    return h.hexdigest()


def fingerprint(trace: Trace) -> str:
    """SHA-256 of the ordered message log: per broadcast its send time, kind,
    sender and payload fields (a plan's trajectory by its coefficients), and
    per receiver its id, delivery time and whether it was lost. Two runs with
    the same fingerprint exchanged the same messages at the same instants,
    so they moved the same way."""
    return _hash_log(trace, payloads=True)


def event_fingerprint(trace: Trace) -> str:
    """The same hash without the payloads. Send and delivery times, receivers
    and losses come from clocks, delays and seeded draws, whose arithmetic
    is exact, so this hash is the same under every BLAS kernel even for
    planner runs, whose plans (and so ``fingerprint``) may differ in the
    last bits between kernels."""
    return _hash_log(trace, payloads=False)


def summarize(trace: Trace, *, scenario: str, algorithm: str, seed: int) -> dict:
    """The summary object of SPEC §6."""
    ids = trace.ids
    arrivals = arrival_times(trace)
    travel = travel_time(arrivals)
    samples = window(trace, travel if travel is not None else trace.t_max)
    leader, alive = trace.leader[samples], trace.alive[samples]
    comm, comm_per = failure_pct(disconnected(trace, samples), leader, alive)
    chains = broken_chains(trace, samples)
    routing, routing_per = (failure_pct(chains, leader, alive) if chains is not None
                            else (None, [None] * len(ids)))
    stretch = layer_stretch(trace, samples) if chains is not None else None
    d_min, pair, t_min, collided = proximity(trace)
    down = ~trace.alive[-1]  # failed and not recovered by the end
    survivors = travel_time([a for a, d in zip(arrivals, down.tolist()) if not d])
    speed = np.linalg.norm(trace.vel, axis=2).max(axis=0)
    accel = np.linalg.norm(trace.acc, axis=2).max(axis=0)
    over = (speed > trace.max_speed * (1 + LIMIT_SLACK)) | (accel > trace.max_accel * (1 + LIMIT_SLACK))
    counts = trace.messages.counts(trace.t_end)
    feasible = (travel is not None and travel <= trace.t_max and not collided and not over.any())
    solver = trace.rounds.solver_stats()
    return {
        "scenario": scenario,
        "algorithm": algorithm,
        "seed": seed,
        "feasible": bool(feasible),
        "travel_time_s": _r(travel),
        "robots_failed": [ids[i] for i in np.flatnonzero(down)],
        "travel_time_survivors_s": _r(survivors),
        "comm_failure_pct": _r(comm, 4),
        "routing_failure_pct": _r(routing, 4),
        "layer_stretch": stretch,
        "min_distance_m": _r(d_min),
        "min_distance_pair": None if pair is None else [ids[pair[0]], ids[pair[1]]],
        "min_distance_t": _r(t_min),
        "collisions": len(collided),
        "collision_pairs": [[ids[a], ids[b]] for a, b in sorted(collided)],
        "max_speed": _r(speed.max()),
        "max_accel": _r(accel.max()),
        "limits_exceeded": [ids[i] for i in np.flatnonzero(over)],
        "messages_sent": sum(c["sent"] for c in counts.values()),
        "messages_delivered": sum(c["delivered"] for c in counts.values()),
        "messages_lost": sum(c["lost"] for c in counts.values()),
        "traffic": counts,
        "solver": solver,
        "fingerprint": fingerprint(trace),
        "t_end": _r(trace.t_end),
        "robots": [
            {"id": ids[i], "arrival_s": _r(arrivals[i]), "comm_failure_pct": _r(comm_per[i], 4),
             "routing_failure_pct": _r(routing_per[i], 4), "max_speed": _r(speed[i]),
             "max_accel": _r(accel[i])}
            for i in range(len(ids))
        ],
    }
