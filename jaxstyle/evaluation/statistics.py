"""Summaries over replications and the comparison of two checkpoints (paper Tables 3-4).

Intervals are 1.96 sigma / sqrt(n) with sigma the population standard deviation over n replications (Action2Motion's
formula); ACTOR's tables print 1.96 x variance, reported beside it. Welch's test uses the Welch-Satterthwaite df,
Cohen's d the pooled standard deviation.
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


def welch(a, b, comparisons: int = 1, alpha: float = 0.05) -> dict[str, float]:
    """Welch's two-sided t-test of samples a and b, Cohen's d, Bonferroni significance at alpha/comparisons."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    va, vb = _sample_variance(a), _sample_variance(b)
    na, nb = len(a), len(b)
    se2 = va / na + vb / nb
    if se2 == 0:
        t = 0.0 if a.mean() == b.mean() else math.copysign(math.inf, a.mean() - b.mean())
        df = float(na + nb - 2)
        p = 1.0 if t == 0 else 0.0
    else:
        t = float((a.mean() - b.mean()) / math.sqrt(se2))
        df = float(se2 ** 2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1)))
        p = float(2.0 * scipy.stats.t.sf(abs(t), df))
    pooled = math.sqrt((va + vb) / 2.0)
    gap = float(a.mean() - b.mean())
    d = gap / pooled if pooled > 0 else (0.0 if gap == 0 else math.copysign(math.inf, gap))
    threshold = alpha / max(comparisons, 1)
    return {"t": t, "df": df, "p": p, "cohens_d": d, "alpha": threshold, "significant": bool(p < threshold)}
