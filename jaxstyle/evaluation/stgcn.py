"""The ST-GCN classifier (Yan et al. 2018) used for CRA (by action) and SRA (by style), and its skeleton graph.

Input: standardised positions [B, T, 21, 3]. A batch norm over the 63 input channels, the ten blocks of
``BLOCKS`` (channels times ``width``; < 1 gives the smaller networks this project trains on a CPU), temporal kernel
9, spatial partitioning and learnable edge-importance weights, then global average pooling (the features) and a
linear layer to the classes.

The graph convolution sums, for each joint, its few nonzero adjacency entries as static gathers (``graph_conv``; its
backward pass is the dense contraction's): ``einsum("btvkc,kvw->btwc")`` up to float rounding, and 1.4-1.6x as fast
forward on a CPU (RESULTS.md, Benchmarks).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

from jaxstyle import skeleton

# -- the 21-joint skeleton graph with ST-GCN's spatial partitioning (root, closer, farther) --------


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

    For every node i and neighbour j within one hop (including i itself): j goes to subset 0 if it is as far from
    the center as i, subset 1 if it is closer, subset 2 if it is farther. Columns are normalised by degree.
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

    Each output joint w has at most D entries (k, v, w) != 0; ``rows[j][w]`` is the input row ``v * K + k`` of its
    j-th entry and ``valid[j][w]`` whether that slot holds one (the rest pad).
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


# -- the network ------------------------------------------------------------------------------------

BLOCKS = ((64, 1), (64, 1), (64, 1), (64, 1), (128, 2), (128, 1), (128, 1), (256, 2), (256, 1), (256, 1))


def _dropout(x: jax.Array, rate: float, key: jax.Array | None) -> jax.Array:
    if key is None or rate == 0.0:
        return x
    keep = jax.random.bernoulli(key, 1.0 - rate, x.shape)
    return jnp.where(keep, x / (1.0 - rate), 0.0)


def _gather_sum(h: jax.Array, cols: tuple, weights: jax.Array) -> jax.Array:
    """sum_m weights[m, w] * h[:, :, cols[m][w]] for h [B, T, R, C], weights [M, W] -> [B, T, W, C]."""
    out = None
    for m, col in enumerate(cols):
        term = jnp.take(h, np.asarray(col), axis=2) * weights[m][:, None]
        out = term if out is None else out + term
    return out


def adjacency_slots(adjacency: jax.Array, table: Neighbours) -> jax.Array:
    """The entries [D, V] of `adjacency` [K, V, V] at the table's slots, 0 in padding slots."""
    rows = np.asarray(table.rows)
    w = np.broadcast_to(np.arange(rows.shape[1]), rows.shape)
    return jnp.where(np.asarray(table.valid), adjacency[rows % table.parts, rows // table.parts, w], 0.0)


def _dense(h: jax.Array, adjacency: jax.Array) -> jax.Array:
    b, t, r, c = h.shape
    return jnp.einsum("btvkc,kvw->btwc", h.reshape(b, t, r // adjacency.shape[0], adjacency.shape[0], c), adjacency)


@functools.partial(jax.custom_vjp, nondiff_argnums=(2,))
def graph_conv(h: jax.Array, adjacency: jax.Array, table: Neighbours) -> jax.Array:
    """sum_{v, k} adjacency[k, v, w] * h[b, t, v * K + k]: h [B, T, V*K, C], adjacency [K, V, V] -> [B, T, V, C].

    Forward: the table's nonzero entries as static gathers. Backward: the dense contraction's
    gradient (gathers in the backward pass ran slower here: XLA lays their result out transposed for the next matrix
    product).
    """
    return _gather_sum(h, table.rows, adjacency_slots(adjacency, table))


def _graph_conv_fwd(h, adjacency, table):
    return graph_conv(h, adjacency, table), (h, adjacency)


def _graph_conv_bwd(table, residuals, g):
    return jax.vjp(_dense, *residuals)[1](g)


graph_conv.defvjp(_graph_conv_fwd, _graph_conv_bwd)


class STGCNBlock(nnx.Module):
    """Graph convolution over the K partitions, BN, ReLU, temporal conv, BN, dropout, residual, ReLU."""

    def __init__(self, c_in: int, c_out: int, stride: int, kernel: int, parts: int, joints: int,
                 residual: bool, dropout: float, *, rngs: nnx.Rngs):
        self.parts, self.c_out, self.dropout = parts, c_out, dropout
        self.gcn = nnx.Linear(c_in, parts * c_out, rngs=rngs)
        self.importance = nnx.Param(jnp.ones((parts, joints, joints)))
        self.bn1 = nnx.BatchNorm(c_out, momentum=0.9, rngs=rngs)
        self.tcn = nnx.Conv(c_out, c_out, kernel_size=(kernel, 1), strides=(stride, 1), padding="SAME", rngs=rngs)
        self.bn2 = nnx.BatchNorm(c_out, momentum=0.9, rngs=rngs)
        if not residual:
            self.res_conv, self.res_bn, self.identity = None, None, False
        elif c_in == c_out and stride == 1:
            self.res_conv, self.res_bn, self.identity = None, None, True
        else:
            self.res_conv = nnx.Conv(c_in, c_out, kernel_size=(1, 1), strides=(stride, 1), rngs=rngs)
            self.res_bn = nnx.BatchNorm(c_out, momentum=0.9, rngs=rngs)
            self.identity = False

    def __call__(self, x: jax.Array, adjacency: jax.Array, table: Neighbours, key: jax.Array | None) -> jax.Array:
        b, t, v, _ = x.shape
        h = self.gcn(x).reshape(b, t, v * self.parts, self.c_out)  # row v * K + k
        h = graph_conv(h, adjacency * self.importance[...], table)
        h = jax.nn.relu(self.bn1(h))
        h = _dropout(self.bn2(self.tcn(h)), self.dropout, key)
        if self.res_conv is not None:
            h = h + self.res_bn(self.res_conv(x))
        elif self.identity:
            h = h + x
        return jax.nn.relu(h)


class STGCN(nnx.Module):
    """Motion [B, T, J, 3] -> (pooled features [B, C], logits [B, classes])."""

    def __init__(self, classes: int, joints: int = 21, width: float = 1.0, kernel: int = 9,
                 dropout: float = 0.5, *, rngs: nnx.Rngs):
        partition = spatial_partition(n=joints)
        self.adjacency = nnx.Variable(jnp.asarray(partition))
        self.table = neighbours(partition)
        self.data_bn = nnx.BatchNorm(joints * 3, momentum=0.9, rngs=rngs)
        channels = [max(4, int(round(c * width))) for c, _ in BLOCKS]
        blocks, c_in = [], 3
        for i, ((_, stride), c_out) in enumerate(zip(BLOCKS, channels)):
            blocks.append(STGCNBlock(c_in, c_out, stride, kernel, 3, joints, residual=i > 0,
                                     dropout=dropout, rngs=rngs))
            c_in = c_out
        self.blocks = nnx.List(blocks)
        self.head = nnx.Linear(c_in, classes, rngs=rngs)

    def __call__(self, x: jax.Array, key: jax.Array | None = None) -> tuple[jax.Array, jax.Array]:
        b, t, v, c = x.shape
        h = self.data_bn(x.reshape(b, t, v * c)).reshape(b, t, v, c)
        keys = [None] * len(self.blocks) if key is None else list(jax.random.split(key, len(self.blocks)))
        for block, k in zip(self.blocks, keys):
            h = block(h, self.adjacency[...], self.table, k)
        features = jnp.mean(h, axis=(1, 2))
        return features, self.head(features)
