"""The paper's metrics against plain formulas, the statistics against scipy, the evaluators and eval.py."""

import json
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg
import scipy.stats

from conftest import REPO
from jaxstyle.evaluation import config as eval_config_lib
from jaxstyle.evaluation import evaluators, graph, metrics, protocol, runner, statistics
from jaxstyle import inference, skeleton
from jaxstyle.training.loop import train
from jaxstyle.training.run_files import RunError
from tiny import tiny_config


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
    assert abs(metrics.fid(a, a)) < 1e-6
    shift = np.arange(8.0)
    assert metrics.fid(a, a + shift) == pytest.approx(np.sum(shift ** 2), rel=1e-6)


def test_fid_needs_two_samples():
    with pytest.raises(ValueError, match="two samples"):
        metrics.fid(np.zeros((1, 3)), np.zeros((5, 3)))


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


def test_multimodality_averages_within_class_distances_over_classes():
    # class 0: two points 2 apart; class 1: two points 6 apart; class 2 has one sample and is skipped
    features = np.array([[0.0, 0], [2, 0], [10, 0], [10, 6], [50, 50]])
    labels = np.array([0, 0, 1, 1, 2])
    assert metrics.multimodality(features, labels, np.random.default_rng(0), pairs=20) == pytest.approx(4.0)


# -- statistics ----------------------------------------------------------------------


def test_summary_is_mean_and_1_96_sigma_over_root_n():
    values = np.random.default_rng(2).normal(3.0, 0.5, size=20)
    s = statistics.summarize(values)
    assert s["mean"] == pytest.approx(values.mean())
    assert s["ci95"] == pytest.approx(1.96 * values.std() / np.sqrt(20))
    assert s["n"] == 20


@pytest.mark.parametrize("seed", range(4))
def test_welch_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(0, 1, 20), rng.normal(0.4, 2.0, 15)
    ours = statistics.welch(a, b, comparisons=7)
    ref = scipy.stats.ttest_ind(a, b, equal_var=False)
    assert ours["t"] == pytest.approx(ref.statistic, rel=1e-10)
    assert ours["p"] == pytest.approx(ref.pvalue, rel=1e-9)
    va, vb = a.var(ddof=1) / 20, b.var(ddof=1) / 15
    assert ours["df"] == pytest.approx((va + vb) ** 2 / (va ** 2 / 19 + vb ** 2 / 14))
    assert ours["cohens_d"] == pytest.approx((a.mean() - b.mean()) / np.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2))
    assert ours["alpha"] == pytest.approx(0.05 / 7)
    assert ours["significant"] == (ref.pvalue < 0.05 / 7)


def test_welch_of_identical_constant_samples_is_not_significant():
    out = statistics.welch(np.ones(20), np.ones(20))
    assert out["t"] == 0.0 and out["p"] == 1.0 and not out["significant"]


# -- the ST-GCN graph ----------------------------------------------------------------


def test_spatial_partition_splits_each_joint_neighbourhood_into_root_closer_and_farther():
    a = graph.spatial_partition()
    assert a.shape[0] == 3 and a.shape[1:] == (skeleton.NUM_JOINTS, skeleton.NUM_JOINTS)
    adjacency = (a.sum(0) > 0)
    for child, parent in skeleton.model_edges():  # every bone connects both ways, nothing else does
        assert adjacency[child, parent] and adjacency[parent, child]
    assert adjacency.sum() == 2 * len(skeleton.model_edges()) + skeleton.NUM_JOINTS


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


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    workdir = tmp_path_factory.mktemp("run")
    train(tiny_config(cache), workdir)
    return workdir, cache


@pytest.fixture(scope="module")
def evaluated(tiny_run, tmp_path_factory):
    workdir, cache = tiny_run
    folder = tmp_path_factory.mktemp("evaluators")
    results = runner.evaluate(workdir, _tiny_eval_config(), cache_dir=str(cache), evaluators_dir=str(folder),
                              progress=False)
    return results, folder


def test_evaluate_writes_metrics_and_report(evaluated, tiny_run):
    results, folder = evaluated
    workdir, _ = tiny_run
    saved = json.loads((workdir / "metrics.json").read_text())
    for row in ("real", "model"):
        for metric in ("fid", "accuracy", "diversity", "multimodality"):
            entry = saved["generation"][row][metric]
            assert len(entry["values"]) == 2 and np.isfinite(entry["mean"]), (row, metric)
    for metric in ("cra", "sra"):
        assert 0.0 <= saved["transfer"]["model"][metric]["mean"] <= 1.0
    assert saved["ground_truth"] is not None  # synthetic data has ground-truth renderings
    report = (workdir / "report.md").read_text()
    assert "FID" in report and "SRA" in report
    for name in ("gru_action", "stgcn_action", "stgcn_style"):
        assert (folder / name / "meta.json").is_file()
        assert 0.0 <= results["evaluators"][name]["val_accuracy"] <= 1.0


def test_real_rows_are_the_floor_of_the_model_rows(evaluated):
    results, _ = evaluated
    gen = results["generation"]
    # two shuffles of the real data are far closer than a model trained for 4 steps
    assert gen["real"]["fid"]["mean"] < gen["model"]["fid"]["mean"]
    assert results["transfer"]["real"]["fmd"]["mean"] == 0.0
    gt = results["ground_truth"]
    assert gt["transfer_mpjpe"]["mean"] > 0 and gt["no_transfer_mpjpe"]["mean"] > 0


def test_evaluators_from_another_split_are_refused(evaluated, tiny_run, tmp_path):
    _, folder = evaluated
    copy = tmp_path / "evaluators"
    shutil.copytree(folder, copy)
    meta_path = copy / "gru_action" / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["train_files"] = meta["train_files"][1:]
    meta_path.write_text(json.dumps(meta))
    workdir, cache = tiny_run
    with pytest.raises(RunError, match="another dataset or split"):
        runner.evaluate(workdir, _tiny_eval_config(), cache_dir=str(cache), evaluators_dir=str(copy),
                        progress=False, write=False)


def _eval_py(*args):
    return subprocess.run([sys.executable, "eval.py", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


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


def test_deduplicated_transfer_equals_stylizing_every_pair(tiny_run):
    workdir, cache = tiny_run
    run = inference.load_run(workdir)
    ds = inference.load_dataset(run, str(cache))
    ctx = protocol.Context(run, ds, {}, _tiny_eval_config())
    content, ref, target = protocol.transfer_pairs(ds, np.random.default_rng(3), 16)
    assert len(np.unique(content)) < len(content)  # each content meets every style
    fast = protocol._stylize(ctx, content, ref)
    direct = run.stylize(ctx.motion(content), ds.mask[content], ctx.motion(ref), ds.mask[ref])
    assert fast.shape == direct.shape == (len(content), *ds.windows.shape[1:])
    np.testing.assert_allclose(fast, direct, rtol=1e-4, atol=1e-5)
