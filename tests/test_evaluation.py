"""The paper's metrics against plain formulas, the statistics against scipy, the evaluators and eval.py."""

import functools
import json
import math
import pathlib
import re
import shutil
import subprocess
import sys

import jax
import numpy as np
import optax
import pytest
import scipy.linalg
import scipy.stats

from conftest import REPO, copy_run
from jaxstyle.evaluation import config as eval_config_lib
from jaxstyle.evaluation import evaluators, independent, metrics, protocol, report, runner, statistics, stgcn
from jaxstyle import contacts, inference, skeleton
from jaxstyle.data import cache as cache_lib
from jaxstyle.training.run_files import RunError


# -- metrics -------------------------------------------------------------------------


def _naive_fid(a, b):
    mu_a, mu_b = a.mean(0), b.mean(0)
    ca = (a - mu_a).T @ (a - mu_a) / (len(a) - 1)
    cb = (b - mu_b).T @ (b - mu_b) / (len(b) - 1)
    # Tr (Ca Cb)^1/2 from the eigenvalues of Ca^1/2 Cb Ca^1/2 (symmetric, so real and >= 0)
    w, v = np.linalg.eigh(ca)
    root_a = v @ np.diag(np.sqrt(np.clip(w, 0, None))) @ v.T
    lam = np.clip(np.linalg.eigvalsh(root_a @ cb @ root_a), 0, None)
    return np.sum((mu_a - mu_b) ** 2) + np.trace(ca) + np.trace(cb) - 2 * np.sqrt(lam).sum()


def test_fid_matches_a_plain_computation_and_is_zero_for_identical_sets():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(300, 8))
    b = rng.normal(size=(200, 8)) @ rng.normal(size=(8, 8)) * 0.5 + 1.0
    assert metrics.fid(a, b) == pytest.approx(_naive_fid(a, b), rel=1e-6)
    assert 0.0 <= metrics.fid(a, a) < 1e-6  # never the negative rounding error: a distance
    shift = np.arange(8.0)
    assert metrics.fid(a, a + shift) == pytest.approx(np.sum(shift ** 2), rel=1e-6)


@pytest.mark.parametrize("samples, sign", [(50, "<"), (64, "=")])
def test_fid_with_no_more_samples_than_dimensions_is_unavailable(samples, sign):
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(samples, 64)), rng.normal(size=(300, 64))
    for x, y in ((a, b), (b, a)):
        got = metrics.fid(x, y)
        assert isinstance(got, metrics.Unavailable)
        assert got.reason == f"{samples} samples {sign} 64 dims"
    assert isinstance(metrics.fid(rng.normal(size=(65, 64)), b), float)


def test_fid_refuses_an_imaginary_square_root_above_the_tolerance(monkeypatch):
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(100, 4)), rng.normal(size=(100, 4))
    real = metrics.fid(a, b)
    true_sqrtm = scipy.linalg.sqrtm
    monkeypatch.setattr(metrics.scipy.linalg, "sqrtm", lambda m: true_sqrtm(m) + 1e-3j)
    with pytest.raises(metrics.FrechetError, match="imaginary part 0.001"):
        metrics.fid(a, b)
    failed = metrics.frechet_or_unavailable(a, b)
    assert isinstance(failed, metrics.Unavailable) and failed.reason.startswith("failed: ")
    monkeypatch.setattr(metrics.scipy.linalg, "sqrtm", lambda m: true_sqrtm(m) + 1e-12j)  # rounding
    assert metrics.fid(a, b) == pytest.approx(real, rel=1e-9)


def test_fid_refuses_a_negative_distance_beyond_rounding(monkeypatch):
    rng = np.random.default_rng(1)
    a = rng.normal(size=(100, 4))
    real_sqrtm = metrics.scipy.linalg.sqrtm
    monkeypatch.setattr(metrics.scipy.linalg, "sqrtm", lambda m: 3.0 * real_sqrtm(m))
    with pytest.raises(metrics.FrechetError, match="negative"):
        metrics.fid(a, a)


def test_fid_needs_two_samples():
    with pytest.raises(ValueError, match="two samples"):
        metrics.fid(np.zeros((1, 3)), np.zeros((5, 3)))


def test_kid_of_a_hand_computed_case():
    # d = 1, k(x, y) = (x y + 1)^3. Within a = {0, 1}: k(0, 1) = 1; within b = {1, 2}: k(1, 2) = 27;
    # across: k(0, 1) = 1, k(0, 2) = 1, k(1, 1) = 8, k(1, 2) = 27, mean 37 / 4. KID = 1 + 27 - 2 * 9.25 = 9.5.
    assert metrics.kid(np.array([[0.0], [1.0]]), np.array([[1.0], [2.0]])) == pytest.approx(9.5)
    # d = 2 divides the dot product: a = {(0, 0), (1, 1)}, b = {(1, 1), (2, 0)}: within a k = 1, within b
    # (2/2 + 1)^3 = 8, across 1, 1, 8, 8 (mean 4.5): KID = 1 + 8 - 9 = 0
    assert metrics.kid(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[1.0, 1.0], [2.0, 0.0]])) == pytest.approx(0.0)
    assert metrics.kid(np.zeros((1, 3)), np.zeros((5, 3))) == metrics.Unavailable("1 sample(s) on a side; KID needs 2")


def test_kid_matches_a_brute_force_double_sum():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 5)), rng.normal(0.3, 1.2, size=(9, 5))

    def k(x, y):
        return (float(np.dot(x, y)) / 5 + 1.0) ** 3

    within_a = sum(k(a[i], a[j]) for i in range(7) for j in range(7) if i != j) / (7 * 6)
    within_b = sum(k(b[i], b[j]) for i in range(9) for j in range(9) if i != j) / (9 * 8)
    across = sum(k(x, y) for x in a for y in b) / (7 * 9)
    assert metrics.kid(a, b) == pytest.approx(within_a + within_b - 2 * across, rel=1e-12)


def test_kid_has_no_small_sample_bias_where_fid_has_a_large_one():
    # one distribution on both sides, 12 samples against 12 in 8 dimensions, 300 draws
    rng = np.random.default_rng(1)
    draws = [(rng.normal(size=(12, 8)), rng.normal(size=(12, 8))) for _ in range(300)]
    kids = np.asarray([metrics.kid(a, b) for a, b in draws])
    fids = np.asarray([metrics.fid(a, b) for a, b in draws])
    assert abs(kids.mean()) < 3 * kids.std() / np.sqrt(len(kids))  # unbiased: 0 within its error
    assert fids.mean() > 3 and fids.min() > 0  # the Frechet distance of one law (trace 8 a side): far from 0


def test_accuracy_and_confusion():
    labels = np.array([0, 1, 2, 2])
    logits = np.eye(3)[[0, 2, 2, 1]]
    assert metrics.accuracy(logits, labels) == 0.5
    assert metrics.accuracy(np.array([0, 1, 2, 2]), labels) == 1.0
    np.testing.assert_array_equal(metrics.confusion(logits.argmax(1), labels, 3),
                                  [[1, 0, 0], [0, 0, 1], [0, 1, 1]])


def test_diversity_is_the_mean_distance_of_the_drawn_pairs():
    features = np.random.default_rng(1).normal(size=(50, 4))
    got = metrics.diversity(features, np.random.default_rng(7), pairs=200)
    rng = np.random.default_rng(7)
    i, j = rng.integers(0, 50, 200), rng.integers(0, 50, 200)
    assert got == pytest.approx(np.mean([np.linalg.norm(features[a] - features[b]) for a, b in zip(i, j)]))


def test_multimodality_draws_both_members_of_a_pair_independently_as_action2motion():
    # class 0: two points 2 apart (a pair is one point twice half the time: expected distance 1);
    # class 1: 0, 3, 6 on a line (expected |i - j| over independent uniform draws: 24 / 9);
    # class 2: one sample, every pair is that sample twice (distance 0, counted as in Action2Motion).
    features = np.array([[0.0, 0], [2, 0], [10, 0], [10, 3], [10, 6], [50, 50]])
    labels = np.array([0, 0, 1, 1, 1, 2])
    got = metrics.multimodality(features, labels, np.random.default_rng(0), pairs=20000)
    assert got == pytest.approx((1.0 + 24 / 9 + 0.0) / 3, abs=0.02)


def test_multimodality_per_class_is_the_mean_of_its_drawn_pairs():
    rng = np.random.default_rng(5)
    features, labels = rng.normal(size=(40, 3)), rng.integers(0, 4, 40)
    got = metrics.multimodality(features, labels, np.random.default_rng(9), pairs=7)
    draw, want = np.random.default_rng(9), []
    for c in range(4):
        idx = np.flatnonzero(labels == c)
        i, j = draw.choice(idx, 7), draw.choice(idx, 7)
        want.append(np.mean([np.linalg.norm(features[x] - features[y]) for x, y in zip(i, j)]))
    assert got == pytest.approx(np.mean(want))


# -- statistics ----------------------------------------------------------------------


def test_summary_is_mean_and_1_96_sigma_over_root_n():
    values = np.random.default_rng(2).normal(3.0, 0.5, size=20)
    s = statistics.summarize(values)
    assert s["mean"] == pytest.approx(values.mean())
    assert s["ci95"] == pytest.approx(1.96 * values.std() / np.sqrt(20))
    assert s["n"] == 20


def test_summary_counts_failed_replications_and_keeps_their_reasons():
    s = statistics.summarize([1.0, 3.0, metrics.Unavailable("failed: x"), float("nan"), None])
    assert s["n"] == 2 and s["mean"] == 2.0 and s["replications"] == 5 and s["failed"] == 3
    assert s["failures"] == {"failed: x": 1, "non-finite value (nan)": 1, "no value": 1}
    assert "unavailable" not in s
    none = statistics.summarize([metrics.Unavailable("50 samples < 64 dims")] * 20)
    assert none["n"] == 0 and none["failed"] == 20 and np.isnan(none["mean"])
    assert none["unavailable"] == "50 samples < 64 dims"
    assert report.cell(none, False) == "n/a (50 samples < 64 dims)"
    assert report.cell(s, True) == f"200.00 ± {196 / np.sqrt(2):.2f} (3 of 5 replications failed)"
    assert statistics.finite_values({"values": [1.0, None, 2.0]}) == [1.0, 2.0]


def _summary(values):
    return {**statistics.summarize(values), "values": [None if isinstance(v, metrics.Unavailable) else v
                                                      for v in values]}


def test_comparison_of_single_checkpoints_is_paired_and_says_why_where_it_cannot_be_made():
    good = _summary([1.0, 2.0, 3.0])
    gone = _summary([metrics.Unavailable("50 samples < 64 dims")] * 3)
    base = {"transfer": {"model": {"cra": good, "sra": good, "fmd": gone}, "real": {"cra": good, "sra": good}}}
    other = {"transfer": {"model": {"cra": _summary([1.5, 2.0, 3.1]), "sra": gone, "fmd": good}}}
    text = report.comparison_tables("a", [("a", base)], [("b", [("b", other)])])
    fmd = next(line for line in text.splitlines() if line.startswith("FMD"))
    assert "n/a (50 samples < 64 dims)" in fmd and "2+ replications with a value on both sides; 0" in fmd
    cra = next(line for line in text.splitlines() if line.startswith("CRA"))
    ref = scipy.stats.ttest_rel([1.0, 2.0, 3.0], [1.5, 2.0, 3.1])
    assert "paired t, between checkpoints (3 shared replications)" in cra
    assert f"{ref.statistic:.3f}" in cra and repr(float(ref.pvalue)) in cra
    # the one test of the family: Holm leaves its p as it is
    assert "over all 1 tests" in text and cra.count(repr(float(ref.pvalue))) == 2
    # both forms say what the samples are: a checkpoint's replications, not training runs with other seeds
    assert text.splitlines()[1] == report.SCOPE_CHECKPOINTS and "other seeds" in report.SCOPE_CHECKPOINTS
    assert report.SCOPE_RUNS not in text
    assert report.SCOPE_CHECKPOINTS in report.comparison_tables("a", [("a", base)], [("b", [("b", other)])],
                                                                markdown=True)


def _fake_run(seed, shift=0.0, replications=5):
    """A metrics.json-like result whose transfer SRA and CRA replications are drawn around a run mean."""
    rng = np.random.default_rng(seed)
    centre = 0.5 + shift + 0.02 * rng.normal()
    return {"replications": replications,
            "transfer": {"model": {"sra": _summary((centre + 0.01 * rng.normal(size=replications)).tolist()),
                                   "cra": _summary((0.9 + 0.01 * rng.normal(size=replications)).tolist())}}}


def test_comparison_of_groups_is_welch_over_the_runs_means_with_holm_over_the_family():
    a = [(f"a{k}", _fake_run(k)) for k in range(3)]
    b = [(f"b{k}", _fake_run(10 + k, shift=0.1)) for k in range(3)]
    c = [(f"c{k}", _fake_run(20 + k)) for k in range(2)]
    text = report.comparison_tables("a0,a1,a2", a, [("b", b), ("c", c)])
    lines = text.splitlines()
    assert report.SCOPE_RUNS in text and report.SCOPE_CHECKPOINTS not in text
    assert "over all 4 tests" in text
    tests = {}
    for name, other in (("b", b), ("c", c)):
        for key, title in (("cra", "CRA %"), ("sra", "SRA %")):
            ours = [r["transfer"]["model"][key]["mean"] for _, r in a]
            theirs = [r["transfer"]["model"][key]["mean"] for _, r in other]
            tests[(title, name)] = scipy.stats.ttest_ind(ours, theirs, equal_var=False)
    ps = [t.pvalue for t in tests.values()]
    order = np.argsort(ps)
    holm = {}
    running = 0.0
    for k, i in enumerate(order):  # Holm's step-down, written out
        running = max(running, min(1.0, (4 - k) * float(ps[i])))
        holm[list(tests)[i]] = running
    for (title, name), ref in tests.items():
        line = next(l for l in lines if l.startswith(title) and f"  {name}  " in l)
        n = 3 if name == "b" else 2
        assert f"Welch's t over training runs (3 and {n} runs)" in line, line
        assert f"{ref.statistic:.3f}" in line and repr(float(ref.pvalue)) in line
        assert repr(holm[(title, name)]) in line
    # a group cell holds the runs' mean and the runs' own means
    sra = [100 * r["transfer"]["model"]["sra"]["mean"] for _, r in a]
    assert " / ".join(f"{v:.2f}" for v in sra) in text
    grouped = report.group_results(a)
    assert grouped["transfer"]["model"]["sra"]["n"] == 3
    assert grouped["transfer"]["model"]["sra"]["mean"] == pytest.approx(np.mean(sra) / 100)
    assert "3 training runs, each the mean of its 5 replications" in report.tables(grouped)


def test_a_group_against_a_single_run_and_checkpoints_of_other_splits_are_no_test():
    a = [(f"a{k}", _fake_run(k)) for k in range(3)]
    out = report.compare(a, a[:1], "transfer", "model", "sra")
    assert out.startswith("n/a (3 against 1 runs")
    other_split = [("b", {**_fake_run(5), "dataset_key": "another"})]
    assert report.compare(a[:1], other_split, "transfer", "model", "sra").startswith("n/a (evaluated on other data")


@pytest.mark.parametrize("seed", range(4))
def test_welch_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(0, 1, 20), rng.normal(0.4, 2.0, 15)
    ours = statistics.welch(a, b)
    ref = scipy.stats.ttest_ind(a, b, equal_var=False)
    assert ours["t"] == pytest.approx(ref.statistic, rel=1e-10)
    assert ours["p"] == pytest.approx(ref.pvalue, rel=1e-9)
    va, vb = a.var(ddof=1) / 20, b.var(ddof=1) / 15
    assert ours["df"] == pytest.approx((va + vb) ** 2 / (va ** 2 / 19 + vb ** 2 / 14))
    assert ours["n"] == (20, 15)


@pytest.mark.parametrize("seed", range(4))
def test_paired_matches_scipy_ttest_rel(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(0, 1, 20)
    b = a + rng.normal(0.2, 0.3, 20)  # the same replications, scored by two checkpoints
    ours = statistics.paired(a, b)
    ref = scipy.stats.ttest_rel(a, b)
    assert ours["t"] == pytest.approx(ref.statistic, rel=1e-10)
    assert ours["p"] == pytest.approx(ref.pvalue, rel=1e-9)
    assert ours["df"] == 19 and ours["n"] == (20, 20)
    # pairing matters: Welch's test on the same values is far weaker here
    assert ours["p"] < scipy.stats.ttest_ind(a, b, equal_var=False).pvalue
    with pytest.raises(ValueError, match="as many values on each side, got 20 and 19"):
        statistics.paired(a, b[:19])


def test_cohens_d_uses_the_df_weighted_pooled_sd():
    a, b = [1.0, 2.0, 3.0, 6.0], [2.0, 4.0]
    # by hand: var(a, ddof 1) = 14/3 (mean 3: 4 + 1 + 0 + 9 = 14), var(b) = 2 (mean 3);
    # pooled = sqrt((3 * 14/3 + 1 * 2) / 4) = sqrt(4) = 2; d = (3 - 3) / 2 = 0; shift b by 1: d = -0.5
    assert statistics.pooled_sd(np.asarray(a), np.asarray(b)) == pytest.approx(2.0)
    assert statistics.cohens_d(a, [3.0, 5.0]) == pytest.approx(-0.5)
    assert statistics.welch(a, [3.0, 5.0])["cohens_d"] == pytest.approx(-0.5)
    # the unweighted mean of the variances would give sqrt((14/3 + 2) / 2) instead
    assert statistics.cohens_d(a, [3.0, 5.0]) != pytest.approx(-1.0 / np.sqrt((14 / 3 + 2) / 2))


def test_holm_matches_a_hand_computed_family_and_the_step_down_rule():
    adjusted, rejected = statistics.holm([0.01, 0.04, 0.03, 0.005])
    # sorted 0.005 * 4 = 0.02, 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> raised to 0.06
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert rejected == [True, False, False, True]
    rng = np.random.default_rng(0)
    for _ in range(200):
        m = int(rng.integers(1, 9))
        p = rng.uniform(0, 0.1, m) ** rng.uniform(0.5, 3)
        alpha = 0.05
        order = np.argsort(p)
        want = np.zeros(m, bool)
        for k, i in enumerate(order):  # reject while p_(k) <= alpha / (m - k), stop at the first that is not
            if p[i] > alpha / (m - k):
                break
            want[i] = True
        assert statistics.holm(p, alpha)[1] == want.tolist()
    assert statistics.holm([]) == ([], [])


def test_welch_of_identical_constant_samples_is_not_significant():
    out = statistics.welch(np.ones(20), np.ones(20))
    assert out["t"] == 0.0 and out["p"] == 1.0
    assert statistics.paired(np.ones(5), np.ones(5))["p"] == 1.0


def test_welch_of_different_constant_samples_is_an_infinite_t_not_a_rounding_artefact():
    # np.var of twenty 0.1s is 2e-34, not 0: a naive test reports t = -1e16 instead of -inf.
    out = statistics.welch(np.full(20, 0.1), np.full(20, 0.3))
    assert out["t"] == -math.inf and out["p"] == 0.0
    assert out["cohens_d"] == -math.inf
    assert statistics.paired(np.full(5, 0.1), np.full(5, 0.3))["t"] == -math.inf


# -- the ST-GCN graph ----------------------------------------------------------------


def test_spatial_partition_splits_each_joint_neighbourhood_into_root_closer_and_farther():
    a = stgcn.spatial_partition()
    assert a.shape[0] == 3 and a.shape[1:] == (skeleton.NUM_JOINTS, skeleton.NUM_JOINTS)
    adjacency = (a.sum(0) > 0)
    for child, parent in skeleton.model_edges():  # every bone connects both ways, nothing else does
        assert adjacency[child, parent] and adjacency[parent, child]
    assert adjacency.sum() == 2 * len(skeleton.model_edges()) + skeleton.NUM_JOINTS


def test_graph_conv_equals_the_dense_contraction_forward_and_backward():
    jnp = jax.numpy
    parts = stgcn.spatial_partition()
    k, v, _ = parts.shape
    table = stgcn.neighbours(parts)
    rng = np.random.default_rng(0)
    importance = jnp.asarray(rng.uniform(0.5, 2.0, parts.shape))  # the learnt edge weights
    h = jnp.asarray(rng.normal(size=(2, 3, v * k, 4)))
    probe = jnp.asarray(rng.normal(size=(2, 3, v, 4)))

    def gathered(h, importance):
        return stgcn.graph_conv(h, parts * importance, table)

    def dense(h, importance):
        return jnp.einsum("btvkc,kvw->btwc", h.reshape(2, 3, v, k, 4), parts * importance)

    np.testing.assert_allclose(np.asarray(gathered(h, importance)), np.asarray(dense(h, importance)),
                               rtol=1e-5, atol=1e-5)
    grads = [jax.grad(lambda *a, f=f: jnp.sum(f(*a) * probe), (0, 1))(h, importance) for f in (gathered, dense)]
    for got, want in zip(*grads):  # d/dh and d/dimportance (zero off the graph in both)
        np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-5, atol=1e-5)
    # every nonzero entry has a slot, and the padding slots hold none
    assert int(np.sum(table.valid)) == int(np.count_nonzero(parts))
    assert np.isclose(float(stgcn.adjacency_slots(jnp.asarray(parts), table).sum()), parts.sum(), rtol=1e-6)


# -- evaluators and eval.py on a tiny run --------------------------------------------


def _tiny_eval_config():
    cfg = eval_config_lib.eval_config()
    cfg.replications = 2
    cfg.transfer_contents = 16
    cfg.examples = 1
    cfg.gru.hidden = 16
    cfg.gru.steps = 30
    cfg.stgcn.steps = 30
    cfg.stgcn.width = 0.125
    return cfg


def _tiny_context(workdir, cache, folder) -> protocol.Context:
    """The protocol's context of a run on the tiny data, with the module's evaluators."""
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    cfg = _tiny_eval_config()
    return protocol.Context(run, ds, evaluators.get_evaluators(ds, cfg, folder, False), cfg)


@pytest.fixture(scope="module")
def tiny_run(tiny_run, tmp_path_factory):
    """This module's own copy of the session's tiny run (conftest): evaluating it writes into it."""
    return tiny_run._replace(workdir=copy_run(tiny_run.workdir, tmp_path_factory.mktemp("tiny-run")))


@pytest.fixture(scope="module")
def evaluated(tiny_run, tmp_path_factory):
    workdir, cache = tiny_run
    folder = tmp_path_factory.mktemp("evaluators")
    results = runner.evaluate(workdir, _tiny_eval_config(), cache_dir=str(cache), evaluators_dir=str(folder),
                              progress=False)
    return results, folder


def _fmd_reason(results):
    contents = min(16, results["val_windows"])  # the distinct contents of a replication
    dims = max(4, round(256 * 0.125))           # the ST-GCN's pooled features at width 0.125
    return f"{contents} samples {'<' if contents < dims else '='} {dims} dims", contents < dims


def test_evaluate_writes_metrics_and_report(evaluated, tiny_run):
    results, folder = evaluated
    workdir, cache = tiny_run
    saved = json.loads((workdir / "metrics.json").read_text())
    for row in ("real", "model"):
        for metric in ("accuracy", "diversity", "multimodality"):
            entry = saved["generation"][row][metric]
            assert len(entry["values"]) == 2 and np.isfinite(entry["mean"]), (row, metric)
            assert entry["mean"] == pytest.approx(np.mean(entry["values"])) and entry["failed"] == 0
    transfer = saved["transfer"]
    for metric in ("cra", "sra"):
        entry = transfer["model"][metric]
        assert entry["mean"] == pytest.approx(np.mean(entry["values"]))
        # every replication has as many transfers: the mean accuracy is the confusion matrix's diagonal share
        matrix = np.asarray(saved["confusion"][metric])
        assert entry["mean"] == pytest.approx(np.trace(matrix) / matrix.sum())
    # doing nothing keeps every content's action: the same CRA as the real contents themselves
    assert transfer["no_transfer"]["cra"]["values"] == transfer["real"]["cra"]["values"]
    assert "named" not in transfer  # the paper's per-joint code has no code per style to name
    assert saved["ground_truth"] is not None  # synthetic data has ground-truth renderings
    report_text = (workdir / "report.md").read_text()
    assert "FID" in report_text and "SRA" in report_text and "ST-GCN width 0.125" in report_text
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    # the independent check: every action with training windows, the judge's counts, the physical statistics
    check = saved["independent"]
    trained = [a for k, a in enumerate(ds.actions) if (ds.action[ds.train_indices] == k).any()]
    assert list(check) == trained and "Independent check of generation" in report_text
    for k, name in enumerate(ds.actions):
        if name in check:
            n_val = int((ds.action[ds.val_indices] == k).sum())
            assert check[name]["real"]["n"] == n_val and 0 <= check[name]["real"]["recognised"] <= n_val
            assert check[name]["generated"]["n"] == _tiny_eval_config().independent_samples
            assert set(check[name]["physical"]["generated"]) == set(independent.PHYSICAL)
    for name in ("gru_action", "stgcn_action", "stgcn_style"):
        assert (folder / name / "meta.json").is_file()
        loaded = evaluators.load(name, folder, _tiny_eval_config())
        assert results["evaluators"][name]["val_accuracy"] == evaluators.accuracy_on(loaded, ds, ds.val_indices)


def test_frechet_distances_without_enough_samples_are_unavailable_everywhere(evaluated, tiny_run):
    results, _ = evaluated
    workdir, _ = tiny_run
    saved = json.loads((workdir / "metrics.json").read_text())
    reason, unavailable = _fmd_reason(saved)
    assert unavailable, "the tiny run has fewer validation contents than ST-GCN feature dimensions"
    for row in ("no_transfer", "model"):
        fmd = saved["transfer"][row]["fmd"]
        assert fmd["n"] == 0 and fmd["values"] == [None, None] and fmd["failed"] == 2, row
        assert fmd["unavailable"] == reason and fmd["failures"] == {reason: 2}
    half = min(16, saved["val_windows"]) // 2  # the real row: one half of the contents against the other
    assert saved["transfer"]["real"]["fmd"]["unavailable"] == f"{half} samples < {max(4, round(256 * 0.125))} dims"
    assert f"n/a ({reason})" in (workdir / "report.md").read_text()
    assert f"n/a ({reason})" in report.tables(saved)
    gen = saved["generation"]
    dims = 30  # the GRU's 30-d features
    for row, samples in (("real", saved["generation_samples"]), ("model", saved["generation_samples"]),
                         ("real_heldout", saved["generation_samples_heldout"]),
                         ("model_heldout", saved["generation_samples_heldout"])):
        if samples <= dims:
            assert gen[row]["fid"]["unavailable"] == f"{samples} samples {'<' if samples < dims else '='} {dims} dims"
        else:
            assert gen[row]["fid"]["n"] == 2
        assert gen[row]["kid"]["n"] == 2, row  # KID is given at any size of 2+
    for row in ("real", "model"):
        assert saved["transfer"][row]["kid"]["n"] == 2, row
    assert saved["transfer"]["no_transfer"]["kid"]["unavailable"] == protocol.SELF_KID.reason


def test_metrics_record_the_evaluator_definition(evaluated, tiny_run):
    workdir, _ = tiny_run
    saved = json.loads((workdir / "metrics.json").read_text())
    assert saved["stgcn_width"] == 0.125
    for name in ("stgcn_action", "stgcn_style"):
        assert saved["evaluators"][name]["definition"] == evaluators.definition(name, _tiny_eval_config())
        assert saved["evaluators"][name]["definition"]["width"] == 0.125
    assert saved["evaluators"]["gru_action"]["definition"]["hidden"] == 16


def test_stgcn_width_is_one_config_value_on_every_backend(monkeypatch):
    cfg = eval_config_lib.eval_config()
    assert cfg.stgcn.width == 0.25
    for backend in ("cpu", "gpu", "tpu"):
        monkeypatch.setattr(evaluators.jax, "default_backend", lambda: backend)
        assert evaluators.stgcn_width(cfg) == 0.25
        assert evaluators.definition("stgcn_style", cfg)["width"] == 0.25
    cfg.stgcn.width = -1.0
    with pytest.raises(ValueError, match=r"stgcn.width = -1.0: the ST-GCN width must be a positive"):
        evaluators.stgcn_width(cfg)


def test_evaluators_cached_before_the_fixed_width_keep_their_definition():
    # An entry written when the width was -1 (resolved to 0.25 on a CPU) records that resolution.
    cfg = eval_config_lib.eval_config()
    old_config = json.loads(cfg.to_json_best_effort())
    old_config["stgcn"]["width"] = -1.0
    meta = {"network": "stgcn", "stgcn_width": 0.25, "config": old_config}
    assert evaluators.recorded_definition(meta) == evaluators.definition("stgcn_action", cfg)
    meta["stgcn_width"] = 1.0  # trained on a GPU then
    assert evaluators.recorded_definition(meta)["width"] == 1.0


def test_real_rows_are_the_floor_of_the_model_rows(evaluated):
    results, _ = evaluated
    gen = results["generation"]
    # two halves of the real data are far closer than a model trained for 4 steps, in both readings
    for real, model in (("real", "model"), ("real_heldout", "model_heldout")):
        if gen[real]["fid"]["n"]:
            assert gen[real]["fid"]["mean"] < gen[model]["fid"]["mean"]
        assert gen[real]["kid"]["mean"] < gen[model]["kid"]["mean"]
    assert gen["real"]["accuracy"]["mean"] > gen["model"]["accuracy"]["mean"]
    gt = results["ground_truth"]
    assert gt["transfer_mpjpe"]["mean"] > gt["no_transfer_mpjpe"]["mean"] > 0


def _edited_copy(folder, tmp_path, name, edit):
    """A copy of the evaluator folder with evaluator `name`'s meta.json changed by `edit`; (copy, meta)."""
    copy = tmp_path / "evaluators"
    shutil.copytree(folder, copy)
    meta_path = copy / name / "meta.json"
    meta = json.loads(meta_path.read_text())
    edit(meta)
    meta_path.write_text(json.dumps(meta))
    return copy, meta


def test_evaluators_of_another_width_are_refused(evaluated, tiny_run, tmp_path):
    _, folder = evaluated
    copy, meta = _edited_copy(folder, tmp_path, "stgcn_action", lambda m: m["definition"].update(width=1.0))
    workdir, cache = tiny_run
    with pytest.raises(RunError, match=r"stgcn_action: this evaluator was trained with another definition than "
                                       r"the evaluation config \(stgcn.width: cached 1.0, config 0.125\)"):
        runner.evaluate(workdir, _tiny_eval_config(), cache_dir=str(cache), evaluators_dir=str(copy),
                        progress=False, write=False)
    explicit = _tiny_eval_config()
    explicit.stgcn.width = 1.0  # another width set explicitly: an evaluator of that width is the one to use
    evaluators.check_definition(evaluators.Evaluator("stgcn_action", None, None, None, meta), explicit, copy)


def test_evaluators_from_another_split_are_refused(evaluated, tiny_run, tmp_path):
    _, folder = evaluated
    copy, _ = _edited_copy(folder, tmp_path, "gru_action", lambda m: m.update(train_files=m["train_files"][1:]))
    workdir, cache = tiny_run
    with pytest.raises(RunError, match="another dataset or split"):
        runner.evaluate(workdir, _tiny_eval_config(), cache_dir=str(cache), evaluators_dir=str(copy),
                        progress=False, write=False)


def _eval_py(*args):
    return subprocess.run([sys.executable, "eval.py", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


def _tiny_eval_flags(folder, cache):
    """eval.py's flags for _tiny_eval_config() and the module's evaluators."""
    return ["--evaluators", folder, "--cache_dir", cache, "--config.replications=2",
            "--config.transfer_contents=16", "--config.examples=1", "--config.gru.hidden=16",
            "--config.gru.steps=30", "--config.stgcn.steps=30", "--config.stgcn.width=0.125"]


def _comparison_rows(stdout: str) -> list[list[str]]:
    """The cells of every row of the printed Tables 3-4, in order (a row is known by its place: both tables have
    an "SRA %" column)."""
    lines = stdout.split("Tables 3-4", 1)[1].split("Table 5 layout", 1)[0].strip().splitlines()[4:]
    return [re.split(r"\s{2,}", line.strip()) for line in lines if line.strip()]


def test_train_py_then_eval_py_compare_reuse_and_fresh(evaluated, tiny_run, tmp_path):
    _, folder = evaluated
    base, cache = tiny_run
    other = tmp_path / "other"
    proc = subprocess.run([sys.executable, "train.py", "--config", f"tests/tiny.py:{cache}",
                           "--config.train.num_steps=2", f"--workdir={other}"],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"done: {other} (step 2)" in proc.stdout
    saved_base = (base / "metrics.json").read_text()
    base_time = (base / "metrics.json").stat().st_mtime_ns
    flags = _tiny_eval_flags(folder, cache)
    proc = _eval_py("--ckpt", other, "--compare", base, *flags)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # the base run's metrics.json is current (same step and settings): reused, not recomputed
    assert (base / "metrics.json").read_text() == saved_base
    assert (base / "metrics.json").stat().st_mtime_ns == base_time
    ours, theirs = json.loads((other / "metrics.json").read_text()), json.loads(saved_base)
    assert ours["step"] == 2 and theirs["step"] == 4
    rows = iter(_comparison_rows(proc.stdout))
    checked, family = 0, []
    for section, row_key, reading in report.COMPARED:
        for key, title, _ in report._columns(section):
            a, b = (report._entry(r, section, row_key, key) for r in (ours, theirs))
            if not a and not b:  # the report leaves such a metric out too
                continue
            row = next(rows)
            assert row[:3] == [title, reading, str(base)], row
            shared = [(x, y) for x, y in zip(a["values"], b["values"]) if x is not None and y is not None]
            if len(shared) < 2:
                assert row[5].startswith("n/a (a paired test needs 2+ replications"), row
                continue
            assert row[5] == "paired t, between checkpoints (2 shared replications)", row
            ref = scipy.stats.ttest_rel(*zip(*shared))
            family.append(float(row[8]))
            if not np.isfinite(ref.statistic):  # no spread in the differences: scipy has no t either
                continue
            assert float(row[6]) == pytest.approx(ref.statistic, abs=5e-4), (title, row)
            assert float(row[8]) == pytest.approx(ref.pvalue, rel=1e-9), (title, row)
            checked += 1
    assert checked >= 2, rows
    assert f"over all {len(family)} tests" in proc.stdout and report.SCOPE_CHECKPOINTS in proc.stdout
    assert f"n/a ({_fmd_reason(ours)[0]})" in proc.stdout  # the FMD cells of the printed tables
    # groups of runs (both metrics.json current now, so reused): the group tables and Welch's t over the runs
    first_time = (other / "metrics.json").stat().st_mtime_ns
    markdown = tmp_path / "tables.md"
    group = _eval_py("--ckpt", f"{other},{base}", "--compare", f"{base},{other}", "--markdown", markdown, *flags)
    assert group.returncode == 0, group.stderr[-3000:]
    assert group.stderr.count("using its metrics.json") == 4  # each run of each group
    assert (other / "metrics.json").stat().st_mtime_ns == first_time
    assert (base / "metrics.json").read_text() == saved_base
    assert "2 training runs, each the mean of its 2 replications" in group.stdout
    assert "Welch's t over training runs (2 and 2 runs)" in group.stdout and report.SCOPE_RUNS in group.stdout
    sra = [ours["transfer"]["model"]["sra"]["mean"], theirs["transfer"]["model"]["sra"]["mean"]]
    assert f"{100 * np.mean(sra):.2f} ± {100 * 1.96 * np.std(sra) / np.sqrt(2):.2f}" in group.stdout
    assert "**Tables 3-4" in markdown.read_text() and "| Ours |" in markdown.read_text()
    # --fresh recomputes a current metrics.json, to the same figures
    fresh = _eval_py("--ckpt", other, "--fresh", *flags)
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    assert (other / "metrics.json").stat().st_mtime_ns != first_time
    recomputed = json.loads((other / "metrics.json").read_text())
    for section in ("generation", "transfer"):  # as JSON text: an unavailable mean is NaN, unequal to itself
        assert json.dumps(recomputed[section], sort_keys=True) == json.dumps(ours[section], sort_keys=True)
    mixed = _eval_py("--ckpt", f"{other},{base}", "--compare", base, *flags)
    assert mixed.returncode != 0 and "Traceback" not in mixed.stderr
    assert mixed.stderr.strip().splitlines()[-1] == (
        f"error: --ckpt names 2 run(s) and --compare {base} 1: compare groups of 2+ training runs with each "
        "other, or single checkpoints")


def test_eval_py_on_a_folder_without_a_checkpoint(tmp_path):
    proc = _eval_py("--ckpt", tmp_path)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines()[-1].startswith("error:")
    assert "no config.json" in proc.stderr or "holds no checkpoint" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_eval_py_on_checkpoints_without_their_config(tiny_run, tmp_path):
    workdir, _ = tiny_run
    shutil.copytree(workdir / "checkpoints", tmp_path / "checkpoints")
    proc = _eval_py("--ckpt", tmp_path)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert "no config.json" in proc.stderr.strip().splitlines()[-1]


def test_evaluator_checkpoint_round_trip(evaluated, tiny_run):
    _, folder = evaluated
    cfg = _tiny_eval_config()
    ev = evaluators.load("stgcn_style", folder, cfg)
    assert ev is not None and ev.meta["classes"] == 8
    x = np.random.default_rng(0).normal(size=(3, 8, skeleton.NUM_JOINTS, 3)).astype(np.float32)
    import jax
    f1, l1 = ev.predict(x, np.full(3, 8), jax.random.key(0))
    f2, l2 = evaluators.load("stgcn_style", folder, cfg).predict(x, np.full(3, 8), jax.random.key(0))
    assert l1.shape == (3, 8)
    np.testing.assert_allclose(l1, l2, rtol=1e-5, atol=1e-6)
    assert evaluators.load("stgcn_style", pathlib.Path(folder) / "nowhere", cfg) is None


def test_evaluator_predictions_do_not_depend_on_the_batch_size(evaluated):
    # The last batch is padded to the one batch shape and cut back: 7 windows in batches of 3 (3 + 3 + 1
    # padded to 3) give the rows of one batch of 7.
    _, folder = evaluated
    ev = evaluators.load("stgcn_action", folder, _tiny_eval_config())
    x = np.random.default_rng(1).normal(size=(7, 8, skeleton.NUM_JOINTS, 3)).astype(np.float32)
    import jax
    f_one, l_one = ev.predict(x, np.full(7, 8), jax.random.key(0))
    f_three, l_three = ev.predict(x, np.full(7, 8), jax.random.key(0), batch=3)
    assert f_three.shape == f_one.shape and l_three.shape == (7, l_one.shape[1])
    np.testing.assert_allclose(l_three, l_one, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(f_three, f_one, rtol=1e-5, atol=1e-5)


# Two ways to the same stylized windows (standardised values of order 1): they run the network on
# other batch shapes, so float32 sums may round apart by a few 1e-5.
_SAME_WINDOWS = dict(rtol=1e-4, atol=1e-4)


def test_deduplicated_transfer_equals_stylizing_every_pair(tiny_run):
    workdir, cache = tiny_run
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    ctx = protocol.Context(run, ds, {}, _tiny_eval_config())
    content, ref, target = protocol.transfer_pairs(ds, np.random.default_rng(3), 16)
    assert len(np.unique(content)) < len(content)  # each content meets every style
    fast = protocol.stylize_pairs(ctx, content, ref)
    direct = run.inject(ctx.motion(content), run.style_code(ctx.motion(ref), ds.mask[ref]), ds.mask[content])
    assert fast.shape == direct.shape == (len(content), *ds.windows.shape[1:])
    np.testing.assert_allclose(fast, direct, **_SAME_WINDOWS)


def test_style_codes_and_content_features_are_computed_once_per_window(tiny_run, monkeypatch):
    from jaxstyle import batching
    workdir, cache = tiny_run
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    ctx = protocol.Context(run, ds, {}, _tiny_eval_config())
    given = []
    over = batching.over_batches

    def counted(call, *arrays, **kwargs):
        given.append(len(arrays[0]))
        return over(call, *arrays, **kwargs)

    monkeypatch.setattr(batching, "over_batches", counted)
    first, second = ds.val_indices[[3, 1, 3]], ds.val_indices[[1, 2, 0]]
    for indices, computed in ((first, [2, 2]), (second, [2, 2]), (first, [])):
        given.clear()
        codes, cf = ctx.style_codes(indices), ctx.content_features(indices)
        assert given == computed  # only the windows not computed before, once each
        want_codes = over(run.style_code, ctx.motion(indices), ds.mask[indices], ds.style[indices])
        np.testing.assert_allclose(codes, want_codes, **_SAME_WINDOWS)
        np.testing.assert_allclose(cf, over(run.content_features, ctx.motion(indices), ds.mask[indices]),
                                   **_SAME_WINDOWS)
    # past the byte budget, results are computed and right but not kept
    monkeypatch.setattr(protocol, "KEEP_BYTES", 0)
    fresh = protocol.Context(run, ds, {}, _tiny_eval_config())
    for _ in range(2):
        given.clear()
        np.testing.assert_allclose(fresh.style_codes(first), ctx.style_codes(first), **_SAME_WINDOWS)
        assert given == [2] and not fresh.kept["style_code"]


def test_each_transfer_pair_is_stylized_and_scored_once_per_evaluation(evaluated, tiny_run, monkeypatch):
    workdir, cache = tiny_run
    _, folder = evaluated
    ctx = _tiny_context(workdir, cache, folder)
    run, ds = ctx.run, ctx.ds
    stylize, stylized = protocol.stylize_pairs, []

    def counted(ctx, content, ref, named=False, size=None, at=None):
        stylized.append(len(content))
        return stylize(ctx, content, ref, named, size, at)

    monkeypatch.setattr(protocol, "stylize_pairs", counted)
    key = jax.random.key(0)
    first = protocol.transfer_pairs(ds, np.random.default_rng(3), 16)[:2]
    second = protocol.transfer_pairs(ds, np.random.default_rng(4), 16)[:2]
    pairs = [set(zip(*p)) for p in (first, second)]
    assert pairs[1] - pairs[0] and pairs[1] & pairs[0]  # the second draw has new pairs and old ones
    for (content, ref), new in ((first, len(pairs[0])), (second, len(pairs[1] - pairs[0])), (first, None)):
        stylized.clear()
        f_act, lg_act, lg_sty, skate = protocol._pair_predictions(ctx, content, ref, key, False)
        assert stylized == ([new] if new else [])  # only the pairs not drawn before, once each
        out = stylize(ctx, content, ref)  # every pair stylized and scored where it is used
        want_f, want_act = ctx.predict("stgcn_action", out, ds.lengths[content], key)
        _, want_sty = ctx.predict("stgcn_style", out, ds.lengths[content], key)
        want_skate = contacts.skating_ratio(run.denormalize(out), ds.spec.fps, ds.height, ds.lengths[content])
        for got, want in ((f_act, want_f), (lg_act, want_act), (lg_sty, want_sty), (skate, want_skate)):
            assert got.shape == want.shape
            np.testing.assert_allclose(got, want, **_SAME_WINDOWS)


def test_transfer_strength_blends_each_contents_own_code_with_the_references(tiny_run):
    workdir, cache = tiny_run
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    content, ref, _ = protocol.transfer_pairs(ds, np.random.default_rng(3), 8)
    cfg = _tiny_eval_config()
    ctx = protocol.Context(run, ds, {}, cfg)
    own = run.style_code(ctx.motion(content), ds.mask[content])
    code = run.style_code(ctx.motion(ref), ds.mask[ref])
    for strength in (0.0, 1.0, 1.5):
        cfg.strength = strength
        got = protocol.stylize_pairs(ctx, content, ref)
        want = run.inject(ctx.motion(content), own + strength * (code - own), ds.mask[content])
        np.testing.assert_allclose(got, want, **_SAME_WINDOWS)
    cfg.strength = -1.0
    with pytest.raises(ValueError, match="eval config strength -1.0: give a finite number >= 0"):
        runner.evaluate(workdir, cfg, cache_dir=str(cache), progress=False, write=False)


def test_a_prototype_run_also_gets_the_style_named_row(evaluated, tiny_run, tmp_path, monkeypatch):
    # A run with a learned code per style: Table 2 adds the transfer with each reference's style named
    # (its table row), next to the paper's row that reads the code from the reference.
    from jaxstyle.training import train
    from tiny import tiny_config
    _, folder = evaluated
    workdir = tmp_path / "prototype"
    train(tiny_config(tiny_run.cache, **{"model.style_pool": "prototype", "loss.style_class": 1.0}), workdir)
    ctx = _tiny_context(workdir, tiny_run.cache, folder)
    run, ds, cfg = ctx.run, ctx.ds, ctx.cfg
    assert run.codes_per_style
    content, ref, target = protocol.transfer_pairs(ds, np.random.default_rng(1000), 16)  # replication 0's pairs
    named = protocol.stylize_pairs(ctx, content, ref, named=True)
    want = run.inject(ctx.motion(content), run.style_code(None, labels=ds.style[ref]), ds.mask[content])
    np.testing.assert_allclose(named, want, **_SAME_WINDOWS)
    assert not np.allclose(named, protocol.stylize_pairs(ctx, content, ref), atol=1e-3)

    kwargs = dict(cache_dir=str(tiny_run.cache), evaluators_dir=str(folder), progress=False)
    results = runner.evaluate(workdir, cfg, **kwargs)
    assert sorted(results["transfer"]) == ["model", "named", "no_transfer", "real", "references"]
    _, logits = ctx.predict("stgcn_style", named, ds.lengths[content], jax.random.key(0))
    assert results["transfer"]["named"]["sra"]["values"][0] == pytest.approx(np.mean(logits.argmax(-1) == target))
    assert len(results["transfer"]["named"]["sra"]["values"]) == cfg.replications
    table = report.tables(results)
    assert report.NAMED_ROW in table and "the paper's protocol reads the code from the reference" in table
    # A metrics.json from before the row existed is not current for such a run: it is computed again.
    saved = json.loads((workdir / "metrics.json").read_text())
    assert runner.is_current(saved, run, cfg) and runner.load_or_evaluate(workdir, cfg, **kwargs) == saved
    del saved["transfer"]["named"]
    assert not runner.is_current(saved, run, cfg)
    (workdir / "metrics.json").write_text(json.dumps(saved))
    calls = []
    monkeypatch.setattr(runner, "evaluate", lambda *args, **kw: calls.append((args, kw)) or "evaluated again")
    assert runner.load_or_evaluate(workdir, cfg, **kwargs) == "evaluated again"
    (args, kw), = calls  # evaluated again, with the run it loaded to check the file handed on and the settings
    assert args == (workdir, cfg) and kw["run"].step == run.step and kw["run"].workdir == workdir
    assert {k: kw[k] for k in kwargs} == kwargs


def test_table_1_reads_training_windows_and_held_out_validation_windows_in_disjoint_halves(evaluated, tiny_run,
                                                                                           monkeypatch):
    workdir, cache = tiny_run
    _, folder = evaluated
    ctx = _tiny_context(workdir, cache, folder)
    ds, cfg = ctx.ds, ctx.cfg
    motions, codes = [], []
    motion, style_codes = protocol.Context.motion, protocol.Context.style_codes
    monkeypatch.setattr(protocol.Context, "motion", lambda self, i: motions.append(np.asarray(i)) or motion(self, i))
    monkeypatch.setattr(protocol.Context, "style_codes",
                        lambda self, i: codes.append(np.asarray(i)) or style_codes(self, i))
    rows = protocol.generation_replication(ctx, 0)
    assert list(rows) == ["real", "model", "real_heldout", "model_heldout"]
    assert [len(c) for c in codes] == [protocol.generation_sample_count(ds, cfg),
                                       protocol.generation_sample_count(ds, cfg, ds.val_indices)]
    for pool, refs in ((ds.train_indices, codes[0]), (ds.val_indices, codes[1])):
        n = len(refs)
        assert n == min(cfg.generation_samples, len(pool) // 2) >= 2
        # GT1 (the windows whose styles the references take) and GT2: the two real sets scored, disjoint halves
        k = next(k for k, m in enumerate(motions) if len(m) == n and set(m) <= set(pool)
                 and np.array_equal(ds.style[m], ds.style[refs]))
        gt1, gt2 = motions[k], motions[k + 1]
        assert set(gt1) | set(gt2) <= set(pool) and not set(gt1) & set(gt2) and len(set(gt2)) == n
        assert set(refs) <= set(pool)  # the held-out reading's references are validation windows too
    for row in rows.values():
        assert sorted(row) == ["accuracy", "diversity", "fid", "kid", "multimodality", "sra"]


def test_table_2_by_content_action_adds_up_to_the_confusion_matrix_and_pools_over_runs(evaluated, tiny_run):
    results, _ = evaluated
    by_action, confusion = results["transfer_by_action"], np.asarray(results["confusion"]["cra"])
    workdir, cache = tiny_run
    ds = inference.load_dataset(inference.load_run(workdir), str(cache))
    drawn = np.unique(np.concatenate([protocol.transfer_pairs(ds, np.random.default_rng(1000 + r), 16)[0]
                                      for r in range(results["replications"])]))  # the replications' contents
    assert list(by_action) == [a for k, a in enumerate(ds.actions) if (ds.action[drawn] == k).any()]
    for name, entry in by_action.items():
        a = ds.actions.index(name)
        # the pairs of a content action and the model row's action hits: the CRA confusion matrix's row
        assert entry["pairs"] == confusion[a].sum() == entry["model"]["pairs"]
        assert entry["model"]["cra"] == confusion[a, a]
        assert entry["no_transfer"]["pairs"] == entry["pairs"]
        assert len(entry["windows"]) == int((ds.action[drawn] == a).sum())
    style_confusion = np.asarray(results["confusion"]["sra"])
    assert sum(e["model"]["sra"] for e in by_action.values()) == np.trace(style_confusion)
    pooled = report.group_results([("a", results), ("b", results)])
    for name, entry in pooled["transfer_by_action"].items():
        assert entry["pairs"] == 2 * by_action[name]["pairs"] and entry["windows"] == by_action[name]["windows"]
        assert entry["model"]["sra"] == 2 * by_action[name]["model"]["sra"]
    table = report.tables(pooled)
    assert "Table 2 by content action" in table and "pooled (hits over pairs)" in table


def test_tallies_of_runs_on_other_splits_pool_their_hits_and_join_their_windows():
    # two runs: other validation windows, and a row ("named") only one of them has
    a = {"punch": {"pairs": 4, "windows": ["p1@0"], "model": {"cra": 3, "sra": 1}, "named": {"cra": 4, "sra": 2}}}
    b = {"punch": {"pairs": 6, "windows": ["p2@0", "p1@0"], "model": {"cra": 2, "sra": 6}},
         "walk": {"pairs": 2, "windows": ["w@4"], "model": {"cra": 2, "sra": 0}}}
    pooled = protocol.merge_tallies([a, b], ["walk", "punch"])
    assert list(pooled) == ["walk", "punch"]
    assert pooled["punch"] == {"pairs": 10, "windows": ["p1@0", "p2@0"], "model": {"cra": 5, "sra": 7, "pairs": 10},
                               "named": {"cra": 4, "sra": 2, "pairs": 4}}
    assert list(protocol.merge_tallies([b], ["punch"])) == ["punch", "walk"]  # an action not named is kept, last
    table = report.by_action_table({"transfer": {"model": {}, "named": {}}, "transfer_by_action": pooled,
                                    "transfer_by_action_runs": [protocol.merge_tallies([t], ["punch"]) for t in (a, b)]})
    punch = next(line for line in table.splitlines() if line.startswith("punch"))
    # 2 windows of 2 clips; Ours 5/10 and 7/10 pooled, the runs' own SRA 1/4 and 6/6; named 4/4, 2/4, one run
    assert punch.split()[1:4] == ["2", "(2)", "10"]
    assert "50.0 / 70.0 [25.0 / 100.0]" in punch and "100.0 / 50.0 [50.0 / -]" in punch


def test_extra_strength_rows_equal_the_protocol_run_at_that_strength(evaluated, tiny_run):
    workdir, cache = tiny_run
    _, folder = evaluated
    ctx = _tiny_context(workdir, cache, folder)
    ctx.cfg.extra_strengths = "1.5"
    rows, preds = protocol.transfer_replication(ctx, 0)
    assert "model_x1.5" in rows and "model_x1.5" in preds["rows"]
    cfg = _tiny_eval_config()
    cfg.strength = 1.5
    alone = protocol.Context(ctx.run, ctx.ds, ctx.evaluators, cfg)  # the same networks, nothing kept
    want, _ = protocol.transfer_replication(alone, 0)
    assert rows["model_x1.5"]["sra"] == want["model"]["sra"] and rows["model_x1.5"]["cra"] == want["model"]["cra"]
    assert rows["model"] != want["model"]
    assert "Ours, strength 1.5 (not the paper's)" in report.tables({"replications": 1, "transfer": {
        k: {m: {"mean": v, "ci95": 0.0, "n": 1} for m, v in r.items() if isinstance(v, float)} for k, r in rows.items()}})
    for bad, why in (("1.5,x", "give a number"), ("1,2", "names a strength twice")):
        ctx.cfg.extra_strengths = bad
        with pytest.raises(ValueError, match=f"eval config extra_strengths={bad!r}.*{why}"):
            protocol.extra_strengths(ctx.cfg)


def test_table_2s_real_distance_is_one_half_of_the_contents_against_the_other(evaluated, tiny_run):
    workdir, cache = tiny_run
    _, folder = evaluated
    ctx = _tiny_context(workdir, cache, folder)
    ds, cfg = ctx.ds, ctx.cfg
    rows, _ = protocol.transfer_replication(ctx, 0)
    rng = np.random.default_rng(1000)  # the replication's draws, in its order
    content, ref, _ = protocol.transfer_pairs(ds, rng, cfg.transfer_contents)
    unique = np.unique(content)
    half, h = rng.permutation(len(unique)), len(unique) // 2
    features, _ = ctx.predict_windows("stgcn_action", unique, jax.random.key(1000))
    assert rows["real"]["kid"] == pytest.approx(metrics.kid(features[half[:h]], features[half[h:2 * h]]))
    assert rows["model"]["kid"] != rows["real"]["kid"]

    def ratio(windows):
        return contacts.skating_ratio(ds.windows[windows], ds.spec.fps, ds.height, ds.lengths[windows]).mean()

    assert rows["real"]["skate_ratio"] == pytest.approx(ratio(unique))
    assert rows["no_transfer"]["skate_ratio"] == pytest.approx(ratio(content))
    assert rows["references"] == {"skate_ratio": pytest.approx(ratio(ref))}


def test_a_metrics_json_of_another_protocol_version_is_computed_again(evaluated, tiny_run, monkeypatch, tmp_path):
    workdir, cache = tiny_run
    _, folder = evaluated
    kwargs = dict(cache_dir=str(cache), evaluators_dir=str(folder), progress=False)
    saved = json.loads((workdir / "metrics.json").read_text())
    assert saved["protocol"] == protocol.VERSION
    monkeypatch.setattr(runner, "evaluate", lambda *a, **k: "computed again")
    cfg = _tiny_eval_config()
    assert runner.load_or_evaluate(workdir, cfg, **kwargs)["protocol"] == protocol.VERSION  # current: reused
    copy = copy_run(workdir, tmp_path)
    (copy / "metrics.json").write_text(json.dumps({**saved, "protocol": protocol.VERSION - 1}))
    assert runner.load_or_evaluate(copy, cfg, **kwargs) == "computed again"


def test_the_default_strength_and_weights_keep_the_settings_key_of_earlier_metrics():
    cfg = eval_config_lib.eval_config()
    before = json.loads(cfg.to_json_best_effort())
    del before["strength"], before["weights"], before["extra_strengths"]  # the settings before these existed
    assert runner.eval_settings_key(cfg) == cache_lib.key_of(before)
    cfg.strength = 1.25
    assert runner.eval_settings_key(cfg) != cache_lib.key_of(before)
    cfg.strength, cfg.weights = 1.0, "last"
    assert runner.eval_settings_key(cfg) != cache_lib.key_of(before)


def test_deterministic_evaluators_score_each_real_window_once_per_evaluation(evaluated, tiny_run, monkeypatch):
    workdir, cache = tiny_run
    _, folder = evaluated
    ctx = _tiny_context(workdir, cache, folder)
    ds = ctx.ds
    rows = []
    predict = evaluators.Evaluator.predict

    def counted(self, motion, *args, **kwargs):
        rows.append((self.name, len(motion)))
        return predict(self, motion, *args, **kwargs)

    monkeypatch.setattr(evaluators.Evaluator, "predict", counted)
    key = jax.random.key(0)
    first, second = ds.val_indices[[4, 0, 2, 0]], ds.val_indices[[1, 2, 5, 4, 1]]
    for indices, computed in ((first, 3), (second, 2), (first, 0)):
        rows.clear()
        features, logits = ctx.predict_windows("stgcn_style", indices, key)
        assert sum(n for _, n in rows) == computed  # only the windows not scored before
        fresh = predict(ctx.evaluators["stgcn_style"], ctx.motion(indices), ds.lengths[indices], key)
        np.testing.assert_allclose(features, fresh[0], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(logits, fresh[1], rtol=1e-5, atol=1e-6)
    assert not ctx.evaluators["gru_action"].deterministic  # its initial state is drawn: called every time
    rows.clear()
    for _ in range(2):
        features, _ = ctx.predict_windows("gru_action", first, key)
    assert rows == [("gru_action", 4), ("gru_action", 4)]
    np.testing.assert_array_equal(features, predict(ctx.evaluators["gru_action"], ctx.motion(first),
                                                    ds.lengths[first], key)[0])


def test_evaluators_trained_together_equal_each_trained_alone(tiny_run, monkeypatch):
    # One program steps both; the GRU trains longer, so its last steps run it alone. Each evaluator must come out
    # as from a training of its own. With XLA's fusion emitters (its default) the weights were equal bit for bit;
    # the suite's older emitters (conftest.py) fuse the joint program differently, so they are compared to float
    # rounding, with Adam's epsilon at 1: at its default, Adam turns the rounding of a gradient that should be zero
    # (a bias under batch normalisation) into a whole step of the learning rate. The training itself moves most
    # weights by more than that tolerance (the check can fail).
    monkeypatch.setattr(evaluators.optax, "adam", functools.partial(optax.adam, eps=1.0))
    workdir, cache = tiny_run
    ds = inference.load_dataset(inference.load_run(workdir), str(cache))
    cfg = _tiny_eval_config()
    cfg.gru.steps, cfg.stgcn.steps = 5, 3
    names, finished = ["gru_action", "stgcn_style"], []
    together = evaluators.train_evaluators(names, ds, cfg, progress=False, done=lambda ev: finished.append(ev.name))
    assert finished == ["stgcn_style", "gru_action"]  # each handed on (saved) as it ends
    for name in names:
        alone = evaluators.train_evaluators([name], ds, cfg, progress=False)[name]
        ev = together[name]
        assert ev.meta["steps"] == (5 if name == "gru_action" else 3) and ev.meta["trained_together"] == names
        for a, b in zip(jax.tree.leaves((ev.params, ev.rest)), jax.tree.leaves((alone.params, alone.rest))):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-8)
        start = np.concatenate([np.ravel(x) for x in jax.tree.leaves(evaluators._setup(name, ds, cfg).state[0])])
        trained = np.concatenate([np.ravel(x) for x in jax.tree.leaves(ev.params)])
        assert np.mean(~np.isclose(trained, start, rtol=1e-5, atol=1e-8)) > 0.5  # most weights moved further
        assert ev.meta["val_accuracy"] == alone.meta["val_accuracy"]


def test_a_synthetic_run_of_an_older_generator_is_told_to_retrain(tiny_run):
    import dataclasses
    run = inference.load_run(tiny_run.workdir)
    assert run.info["synthetic"]
    stale = dataclasses.replace(run, info={**run.info, "key": "0123abcd"})
    with pytest.raises(RunError, match="embedded synthetic data has changed since this run was trained "
                                                  r"\(generator version \d+; cache key \w+ vs 0123abcd\); retrain the run"):
        inference.load_dataset(stale, str(tiny_run.cache))
