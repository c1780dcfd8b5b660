"""A plain NumPy FK written independently of jaxstyle: a loop over joints with rotation matrices."""

import numpy as np


def axis_matrix(axis: str, degrees: np.ndarray) -> np.ndarray:
    """[F, 3, 3] rotation matrices about one axis."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    i = "xyz".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    m[..., i, i] = 1.0
    m[..., j, j] = c
    m[..., k, k] = c
    m[..., j, k] = -s
    m[..., k, j] = s
    return m


def world_positions(names, parents, offsets, channels, values):
    """[F, J, 3] world positions from BVH fields, channels composed left to right."""
    frames = values.shape[0]
    joints = len(names)
    rot = np.zeros((frames, joints, 3, 3))
    pos = np.zeros((frames, joints, 3))
    col = 0
    for j in range(joints):
        local_r = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
        local_t = np.broadcast_to(offsets[j], (frames, 3)).copy()
        for name in channels[j]:
            v = values[:, col]
            col += 1
            if name.endswith("rotation"):
                local_r = local_r @ axis_matrix(name[0].lower(), v)
            else:
                local_t[:, "XYZ".index(name[0])] = v
        p = parents[j]
        if p < 0:
            rot[:, j] = local_r
            pos[:, j] = local_t
        else:
            rot[:, j] = rot[:, p] @ local_r
            pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], local_t)
    return pos
