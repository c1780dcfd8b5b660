"""Forward kinematics in PyTorch, the two ways PyTorch motion code writes it (for bench/bench_fk.py).

``fk_joint_loop`` is the form of the style-transfer peers' code: local quaternions turned into rotation matrices,
then one joint at a time in file order, each joint's global matrix and position written in place into preallocated
tensors (cloning the parent's slice, as autograd needs for in-place writes). ``fk_by_depth`` is the batched form:
every joint of one tree depth in one gather and one quaternion product, the algorithm of ``jaxstyle.kinematics.fk``.
Both take rotations [..., J, 4] (w, x, y, z) and local translations [..., J, 3] and return positions [..., J, 3].
Needs the ``bench`` extra (the CPU build of torch); nothing in the jaxstyle package imports it.
"""

from __future__ import annotations

import torch


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [..., 3, 3] of unit quaternions [..., 4]."""
    w, x, y, z = q.unbind(-1)
    rows = [
        torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ]
    return torch.stack(rows, -2)


def fk_joint_loop(rotations: torch.Tensor, local: torch.Tensor, parents: tuple[int, ...]) -> torch.Tensor:
    """Positions by a loop over the joints in file order, matrices written in place."""
    matrices = quat_to_matrix(rotations)
    out = torch.empty_like(local)
    for j, p in enumerate(parents):
        if p < 0:
            out[..., j, :] = local[..., j, :]
            continue
        parent = matrices[..., p, :, :].clone()
        matrices[..., j, :, :] = torch.matmul(parent, matrices[..., j, :, :].clone())
        out[..., j, :] = torch.matmul(parent, local[..., j, :, None])[..., 0] + out[..., p, :]
    return out


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    return v + w * t + torch.linalg.cross(u, t, dim=-1)


def depth_levels(parents: tuple[int, ...]) -> list[tuple[list[int], list[int]]]:
    """For each tree depth: its joints and, for each, the parent's slot in the level above."""
    depth = []
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    levels, slot = [], {}
    for d in range(max(depth) + 1):
        joints = [j for j, dj in enumerate(depth) if dj == d]
        levels.append((joints, [slot[parents[j]] for j in joints] if d else []))
        slot = {j: k for k, j in enumerate(joints)}
    return levels


def make_fk_by_depth(parents: tuple[int, ...]):
    """fk(rotations, local) -> positions, one gather and one product per tree depth (index tensors built once)."""
    levels = [(torch.tensor(joints), torch.tensor(slots)) for joints, slots in depth_levels(parents)]
    order = torch.argsort(torch.tensor([j for joints, _ in depth_levels(parents) for j in joints]))

    def fk(rotations: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        rots, poss = [], []
        for level, (joints, slots) in enumerate(levels):
            rot, pos = rotations.index_select(-2, joints), local.index_select(-2, joints)
            if level:
                prot = rots[-1].index_select(-2, slots)
                pos = poss[-1].index_select(-2, slots) + quat_rotate(prot, pos)
                rot = quat_mul(prot, rot)
            rots.append(rot)
            poss.append(pos)
        return torch.cat(poss, -2).index_select(-2, order)

    return fk
