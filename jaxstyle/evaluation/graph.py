"""The 21-joint skeleton graph with ST-GCN's spatial partitioning (root, closer, farther)."""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxstyle import skeleton


def hop_distance(edges, n: int) -> np.ndarray:
    """[n, n] graph distances (inf where unreachable)."""
    d = np.full((n, n), np.inf)
    np.fill_diagonal(d, 0)
    for a, b in edges:
        d[a, b] = d[b, a] = 1
    for k in range(n):  # Floyd-Warshall on 21 nodes
        d = np.minimum(d, d[:, k:k + 1] + d[k:k + 1, :])
    return d


def spatial_partition(edges=None, n: int = skeleton.NUM_JOINTS, center: int = skeleton.ROOT) -> np.ndarray:
    """[3, n, n] normalised adjacency of the root, centripetal and centrifugal subsets (Yan et al. 2018).

    For every node i and neighbour j within one hop (including i itself):
    j goes to subset 0 if it is as far from the center as i, subset 1 if it
    is closer, subset 2 if it is farther. Columns are normalised by degree.
    """
    edges = skeleton.model_edges() if edges is None else edges
    hops = hop_distance(edges, n)
    adjacency = (hops <= 1).astype(float)
    degree = adjacency.sum(0)
    normalized = adjacency / degree[None, :]
    to_center = hops[:, center]
    parts = np.zeros((3, n, n))
    for i in range(n):
        for j in range(n):
            if hops[j, i] > 1:
                continue
            if to_center[j] == to_center[i]:
                parts[0, j, i] = normalized[j, i]
            elif to_center[j] < to_center[i]:
                parts[1, j, i] = normalized[j, i]
            else:
                parts[2, j, i] = normalized[j, i]
    return parts.astype(np.float32)


@dataclasses.dataclass(frozen=True)
class Neighbours:
    """Where a partitioned adjacency [K, V, V] is nonzero, as static index tables (hashable: a jit constant).

    Each output joint w has at most D entries (k, v, w) != 0; ``rows[j][w]`` is the input row
    ``v * K + k`` of its j-th entry and ``valid[j][w]`` whether that slot holds one (the rest pad).
    """

    parts: int
    rows: tuple[tuple[int, ...], ...]
    valid: tuple[tuple[bool, ...], ...]


def neighbours(parts: np.ndarray) -> Neighbours:
    """The index tables of the nonzero entries of `parts` [K, V, V] (e.g. ``spatial_partition()``)."""
    k_count, n, _ = parts.shape
    entries = [[v * k_count + k for v in range(n) for k in range(k_count) if parts[k, v, w] != 0]
               for w in range(n)]
    depth = max(len(e) for e in entries)
    rows = np.zeros((depth, n), int)
    valid = np.zeros((depth, n), bool)
    for w, e in enumerate(entries):
        rows[:len(e), w], valid[:len(e), w] = e, True
    return Neighbours(k_count, tuple(map(tuple, rows.tolist())), tuple(map(tuple, valid.tolist())))
