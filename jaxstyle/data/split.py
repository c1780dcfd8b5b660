"""The file-level train/validation split: stratified by style and by action, deterministic from a seed.

Whole groups of files (e.g. one synthetic content in every style) go to one side. Every style and action with two
groups or more gets a validation group and keeps a training group. Groups are chosen greedily, each time the one
whose labels are furthest below their target share (seeded tie-break).
"""

from __future__ import annotations

import collections

import numpy as np


def stratified_split(styles: list[int], actions: list[int], fraction: float, seed: int,
                     groups: list[int] | None = None) -> np.ndarray:
    """Booleans [N]: True where file n goes to validation.

    styles, actions: labels per file; fraction: about the share for validation (0.15 in the paper);
    groups: files of one group id go to the same side and the group takes their labels (default: each
    file its own group).
    """
    n = len(styles)
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"the validation fraction must be between 0 and 1, got {fraction}")
    groups = list(range(n)) if groups is None else list(groups)
    members: dict[int, list[int]] = collections.defaultdict(list)
    for i, g in enumerate(groups):
        members[g].append(i)
    group_ids = sorted(members)
    labels = {g: [("style", styles[i]) for i in members[g]] + [("action", actions[i]) for i in members[g]]
              for g in group_ids}
    total = collections.Counter(label for g in group_ids for label in set(labels[g]))
    file_total = collections.Counter(label for g in group_ids for label in labels[g])
    # Target number of validation *files* per label, at least one where the label has 2+ groups.
    target = {label: max(round(fraction * file_total[label]), 1 if total[label] >= 2 else 0)
              for label in file_total}
    wanted_files = max(1, round(fraction * n))
    rng = np.random.default_rng(seed)
    order = [group_ids[k] for k in rng.permutation(len(group_ids))]
    val_files = collections.Counter()
    val_groups = collections.Counter()
    chosen: set[int] = set()
    count = 0

    def deficit(label):
        return (target[label] - val_files[label]) / max(target[label], 1e-9)

    def allowed(g):  # keep at least one training group for every label
        return all(val_groups[label] + 1 < total[label] for label in set(labels[g]))

    while True:
        candidates = [g for g in order if g not in chosen and allowed(g)]
        if not candidates:
            break
        needy = any(val_files[label] < target[label] for label in target)
        if count >= wanted_files and not needy:
            break
        score = [sum(deficit(label) for label in labels[g]) / len(labels[g]) for g in candidates]
        best = candidates[int(np.argmax(score))]
        if count >= wanted_files and max(score) <= 0:
            break
        chosen.add(best)
        count += len(members[best])
        for label in labels[best]:
            val_files[label] += 1
        for label in set(labels[best]):
            val_groups[label] += 1
    is_val = np.zeros(n, dtype=bool)
    for g in chosen:
        is_val[members[g]] = True
    return is_val
