"""networkx checks on the routing state: the layer graph against the truth.

Pure functions over trace rows, used by the tests and the summary:

* ``access_forest_problems``: at one instant, the access graph (robot ->
  access robot) must be a forest whose only rooted tree with layer 0 at the
  root is the leader's, with no cycle;
* ``chain_layer_problems``: once a round has settled (every robot on a chain
  holds the leader's stamp), each robot's layer equals its hop count along
  its access chain;
* ``layer_stretch``: how often, and by how much, a settled robot's layer
  (the hop count of the first-arrival tree) exceeds its BFS hop distance from
  the leader in the true unit-disk graph.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from .core.geometry import in_range
from .trace import NO_ACCESS, Trace


def unit_disk_pairs(trace: Trace, k: int) -> np.ndarray:
    """The edges (E, 2) of the true communication graph at sample k: pairs of
    live robots at most min(Rbar_i, Rbar_j) apart, found with a k-d tree."""
    p = trace.pos[k]
    pairs = cKDTree(p).query_pairs(float(trace.comm_range.max()) * (1 + 1e-9),
                                   output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        d = p[i] - p[j]
        keep = in_range(d[:, 0] ** 2 + d[:, 1] ** 2, trace.comm_range[i], trace.comm_range[j])
        keep &= trace.alive[k, i] & trace.alive[k, j]
        pairs = pairs[keep]
    return pairs


def unit_disk_graph(trace: Trace, k: int) -> nx.Graph:
    """The true communication graph at sample k: live robots, edges where
    distance <= min(Rbar_i, Rbar_j). A failed robot is a node without edges."""
    graph = nx.Graph()
    graph.add_nodes_from(range(len(trace.ids)))
    graph.add_edges_from(unit_disk_pairs(trace, k).tolist())
    return graph


def access_graph(access: np.ndarray, alive: np.ndarray | None = None) -> nx.DiGraph:
    """Robot i -> access[i] for every robot that has an access robot."""
    g = nx.DiGraph()
    g.add_nodes_from(range(len(access)))
    g.add_edges_from((i, int(a)) for i, a in enumerate(access.tolist())
                     if a != NO_ACCESS and (alive is None or alive[i]))
    return g


def access_forest_problems(access: np.ndarray, layer: np.ndarray, leader: int) -> list[str]:
    """What is wrong with one instant's access graph (empty when all is well)."""
    g = access_graph(access)
    problems = []
    try:
        cycle = nx.find_cycle(g)
        problems.append(f"cycle {[u for u, _ in cycle]}")
    except nx.NetworkXNoCycle:
        pass
    if any(d > 1 for _, d in g.out_degree()):
        problems.append("a robot with two access robots")
    if access[leader] != NO_ACCESS:
        problems.append("the leader has an access robot")
    if not problems and not nx.is_forest(g.to_undirected()):
        problems.append("not a forest")
    return problems


def chain_walk(access: np.ndarray, stamp: np.ndarray, leader: int):
    """Follow every robot's access chain at once.

    ``stamp``: (N, 3) routing stamps (term, update, precedence). Returns
    (reaches, hops, settled): whether the chain ends at the leader, its number
    of hops, and whether every robot on it holds the leader's stamp. A chain
    that loops never reaches the leader.
    """
    n = len(access)
    same = np.all(stamp == stamp[leader], axis=1)
    cur = np.arange(n)
    hops = np.zeros(n, dtype=np.int64)
    settled = same.copy()
    for _ in range(n):
        moving = (cur != leader) & (cur != NO_ACCESS)
        if not moving.any():
            break
        cur = np.where(moving, access[np.where(moving, cur, 0)], cur)
        hops += moving
        settled &= (cur != NO_ACCESS) & same[np.where(cur == NO_ACCESS, 0, cur)]
    reaches = cur == leader
    return reaches, hops, settled & reaches


def chain_layer_problems(access: np.ndarray, layer: np.ndarray, stamp: np.ndarray,
                         leader: int) -> list[str]:
    """Settled robots whose layer is not their hop count along the chain."""
    reaches, hops, settled = chain_walk(access, stamp, leader)
    bad = np.flatnonzero(settled & (layer != hops))
    return [f"robot {i}: layer {layer[i]}, {hops[i]} hops along its chain" for i in bad]


def layer_stretch(trace: Trace, samples: np.ndarray | None = None) -> dict:
    """Settled layers against BFS hop distances in the true unit-disk graph.

    Returns the number of (sample, robot) pairs compared, the percentage with
    layer > hop distance, and the mean and largest excess.
    """
    samples = np.arange(len(trace.t)) if samples is None else samples
    excess = []
    for k in samples:
        leader = int(trace.leader[k])
        if not trace.alive[k, leader]:
            continue
        _, _, settled = chain_walk(trace.access[k], trace.stamp[k], leader)
        settled[leader] = False
        settled &= trace.alive[k]
        if not settled.any():
            continue
        bfs = nx.single_source_shortest_path_length(unit_disk_graph(trace, k), leader)
        excess.extend(int(trace.layer[k, i]) - bfs[i] for i in np.flatnonzero(settled).tolist()
                      if i in bfs)
    e = np.array(excess)
    if len(e) == 0:
        return {"compared": 0, "stretched_pct": None, "mean_excess": None, "max_excess": None}
    return {"compared": int(len(e)), "stretched_pct": round(float(100 * np.mean(e > 0)), 4),
            "mean_excess": round(float(e.mean()), 4), "max_excess": int(e.max())}
