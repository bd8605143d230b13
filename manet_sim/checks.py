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
  the leader in the true unit-disk graph. It works on all samples at once
  (``unit_disk_graphs``, ``scipy.sparse.csgraph``); ``layer_stretch_reference``
  is the per-sample networkx version the tests compare it with.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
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


def unit_disk_graphs(trace: Trace, samples: np.ndarray) -> coo_matrix:
    """The true communication graphs of all ``samples`` as one graph of
    K' N nodes (node k N + i is robot i at the k-th sample), with no edge
    between two samples. Each sample's team is shifted far along x so that
    one k-d tree finds every sample's links."""
    n = len(trace.ids)
    k_n = len(samples)
    pos = trace.pos[samples]  # (K', N, 2)
    reach = float(trace.comm_range.max()) * (1 + 1e-9)
    lo, hi = pos[..., 0].min(), pos[..., 0].max()
    stride = (hi - lo) + 4 * reach + 1.0
    flat = pos.reshape(-1, 2).copy()
    flat[:, 0] += np.repeat(np.arange(k_n) * stride, n)
    pairs = cKDTree(flat).query_pairs(reach, output_type="ndarray")
    alive = trace.alive[samples].reshape(-1)
    if len(pairs):
        a, b = pairs[:, 0], pairs[:, 1]
        d = pos.reshape(-1, 2)[a] - pos.reshape(-1, 2)[b]
        keep = in_range(d[:, 0] ** 2 + d[:, 1] ** 2, trace.comm_range[a % n],
                        trace.comm_range[b % n]) & alive[a] & alive[b]
        pairs = pairs[keep]
    pairs = pairs.reshape(-1, 2)
    return coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                      shape=(k_n * n, k_n * n))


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
    """Follow every robot's access chain at once (``chain_walk_many`` of
    one instant).

    ``stamp``: (N, 3) routing stamps (term, update, precedence). Returns
    (reaches, hops, settled): whether the chain ends at the leader, its number
    of hops, and whether every robot on it holds the leader's stamp. A chain
    that loops never reaches the leader.
    """
    reaches, hops, settled = chain_walk_many(np.asarray(access)[None], np.asarray(stamp)[None],
                                             np.array([leader], dtype=np.intp))
    return reaches[0], hops[0], settled[0]


def chain_walk_many(access: np.ndarray, stamp: np.ndarray, leader: np.ndarray):
    """``chain_walk`` of K instants at once: ``access`` (K, N), ``stamp``
    (K, N, 3), ``leader`` (K,); each result (K, N)."""
    k_n, n = access.shape
    rows = np.arange(k_n)[:, None]
    lead = leader[:, None]
    same = np.all(stamp == stamp[rows[:, 0], leader][:, None, :], axis=2)
    cur = np.broadcast_to(np.arange(n), (k_n, n)).copy()
    hops = np.zeros((k_n, n), dtype=np.int64)
    settled = same.copy()
    for _ in range(n):
        # a row whose chains have all ended changes no more: its last update
        # is applied again with the same values
        moving = (cur != lead) & (cur != NO_ACCESS)
        if not moving.any():
            break
        cur = np.where(moving, access[rows, np.where(moving, cur, 0)], cur)
        hops += moving
        settled &= (cur != NO_ACCESS) & same[rows, np.where(cur == NO_ACCESS, 0, cur)]
    reaches = cur == lead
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
    layer > hop distance, and the mean and largest excess. One multi-source
    BFS over ``unit_disk_graphs`` finds every sample's hop distances from its
    own leader (no edge joins two samples).
    """
    samples = np.arange(len(trace.t)) if samples is None else np.asarray(samples)
    n = len(trace.ids)
    k_n = len(samples)
    leader = trace.leader[samples].astype(np.intp)
    rows = np.arange(k_n)
    alive = trace.alive[samples]
    _, _, settled = chain_walk_many(trace.access[samples], trace.stamp[samples], leader)
    settled[rows, leader] = False
    settled &= alive
    settled[~alive[rows, leader]] = False
    used = settled.any(axis=1)
    if not used.any():
        return _stretch(np.zeros(0, dtype=np.int64))
    hops = dijkstra(unit_disk_graphs(trace, samples), directed=False,
                    indices=(rows * n + leader)[used], unweighted=True,
                    min_only=True).reshape(k_n, n)
    compared = settled & np.isfinite(hops)
    return _stretch(trace.layer[samples][compared].astype(np.int64)
                    - hops[compared].astype(np.int64))


def layer_stretch_reference(trace: Trace, samples: np.ndarray | None = None) -> dict:
    """``layer_stretch`` computed with networkx, one graph per sample."""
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
    return _stretch(np.array(excess, dtype=np.int64))


def _stretch(e: np.ndarray) -> dict:
    if len(e) == 0:
        return {"compared": 0, "stretched_pct": None, "mean_excess": None, "max_excess": None}
    return {"compared": int(len(e)), "stretched_pct": round(float(100 * np.mean(e > 0)), 4),
            "mean_excess": round(float(e.mean()), 4), "max_excess": int(e.max())}
