"""Summaries over replications or runs, the tests that compare checkpoints and configs, and the family's correction.

Intervals are 1.96 sigma / sqrt(n) with sigma the population standard deviation (ddof 0) over n values (Action2Motion's
formula); ACTOR's tables print 1.96 x variance, reported beside it.

Two checkpoints are compared on the replications they share (the same seeds draw the same windows, pairs and
references for both): the paired t-test (``paired``). Two configs are compared on their training runs, one value per
run (its mean over the replications): Welch's t-test with the Welch-Satterthwaite df (``welch``), n = the runs.
Cohen's d divides the gap of the means by the df-weighted pooled standard deviation
sqrt(((n_a - 1) s_a^2 + (n_b - 1) s_b^2) / (n_a + n_b - 2)). Every test of one report is one family, corrected by
Holm's step-down procedure (``holm``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.stats

from jaxstyle.evaluation.metrics import Unavailable


def _failure(value) -> str | None:
    """Why a replication's value is not a finite number, or None when it is one."""
    if value is None:
        return "no value"
    if isinstance(value, Unavailable):
        return value.reason
    if not math.isfinite(float(value)):
        return f"non-finite value ({float(value)})"
    return None


def summarize(values) -> dict[str, Any]:
    """{'mean', 'ci95', 'std', 'n', 'actor_1.96var', 'replications', 'failed', 'failures'[, 'unavailable']}.

    `values`: per replication a number, an ``Unavailable`` or None. Only finite numbers enter the mean; the others
    are counted in 'failed' and 'failures' ({reason: count}), never dropped silently. When none gave a number,
    'unavailable' says why and the figures are NaN.
    """
    values = list(values)
    failures: dict[str, int] = {}
    finite = []
    for value in values:
        reason = _failure(value)
        if reason is None:
            finite.append(float(value))
        else:
            failures[reason] = failures.get(reason, 0) + 1
    out: dict[str, Any] = {"replications": len(values), "failed": len(values) - len(finite), "failures": failures}
    v = np.asarray(finite, np.float64)
    if v.size == 0:
        out["unavailable"] = "; ".join(failures) if failures else "no replications"
        return {"mean": float("nan"), "ci95": float("nan"), "std": float("nan"), "n": 0,
                "actor_1.96var": float("nan"), **out}
    std = float(v.std())
    return {"mean": float(v.mean()), "ci95": 1.96 * std / math.sqrt(v.size), "std": std, "n": int(v.size),
            "actor_1.96var": 1.96 * float(v.var()), **out}


def finite_values(summary: dict[str, Any]) -> list[float]:
    """The per-replication numbers of a summary ('values'), without its failed replications."""
    return [float(x) for x in summary.get("values", []) if x is not None and math.isfinite(float(x))]


def _sample_variance(x: np.ndarray) -> np.float64:
    """var(ddof=1), exactly zero for a constant sample of 2+ values (whose float mean can miss by an ulp,
    which must not turn into a finite t of 1e16)."""
    return np.float64(0.0) if len(x) > 1 and np.all(x == x[0]) else x.var(ddof=1)


def pooled_sd(a: np.ndarray, b: np.ndarray) -> float:
    """The df-weighted pooled standard deviation of two samples (of 2+ values together beyond the first of each)."""
    na, nb = len(a), len(b)
    return math.sqrt(((na - 1) * _sample_variance(a) + (nb - 1) * _sample_variance(b)) / (na + nb - 2))


def cohens_d(a, b) -> float:
    """(mean a - mean b) / ``pooled_sd``; +-inf for different constant samples, 0 for equal ones."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    gap = float(a.mean() - b.mean())
    pooled = pooled_sd(a, b)
    return gap / pooled if pooled > 0 else (0.0 if gap == 0 else math.copysign(math.inf, gap))


def _t_result(gap: float, se2: float, df: float) -> tuple[float, float]:
    """(t, two-sided p) of a mean gap with squared standard error se2; an exact gap with no spread is t = +-inf."""
    if se2 == 0:
        t = 0.0 if gap == 0 else math.copysign(math.inf, gap)
        return t, 1.0 if t == 0 else 0.0
    t = gap / math.sqrt(se2)
    return float(t), float(2.0 * scipy.stats.t.sf(abs(t), df))


def welch(a, b) -> dict[str, Any]:
    """Welch's two-sided t-test of independent samples a and b (2+ values each), and Cohen's d."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    va, vb = _sample_variance(a), _sample_variance(b)
    na, nb = len(a), len(b)
    se2 = float(va / na + vb / nb)
    df = float(na + nb - 2) if se2 == 0 else float(se2 ** 2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1)))
    t, p = _t_result(float(a.mean() - b.mean()), se2, df)
    return {"test": "welch", "n": (na, nb), "t": t, "df": df, "p": p, "cohens_d": cohens_d(a, b)}


def paired(a, b) -> dict[str, Any]:
    """The two-sided paired t-test of a[i] against b[i] (2+ pairs), and Cohen's d of the two samples."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"a paired test needs as many values on each side, got {len(a)} and {len(b)}")
    diff = a - b
    n = len(diff)
    t, p = _t_result(float(diff.mean()), float(_sample_variance(diff) / n), float(n - 1))
    return {"test": "paired", "n": (n, n), "t": t, "df": float(n - 1), "p": p, "cohens_d": cohens_d(a, b)}


def holm(pvalues, alpha: float = 0.05) -> tuple[list[float], list[bool]]:
    """Holm's step-down correction of one family of p-values: (adjusted p-values, rejected at `alpha`), in order.

    Sorted ascending, the k-th smallest (k from 1) is multiplied by m - k + 1 (capped at 1) and raised to the largest
    adjusted value before it; a hypothesis is rejected where its adjusted p is at most `alpha`, which is the
    step-down rule p_(k) <= alpha / (m - k + 1) for it and every smaller one.
    """
    p = np.asarray(pvalues, np.float64)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for k, i in enumerate(order):
        running = max(running, min(1.0, (m - k) * float(p[i])))
        adjusted[i] = running
    return adjusted.tolist(), [bool(x <= alpha) for x in adjusted]
