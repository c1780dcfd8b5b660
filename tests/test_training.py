"""Training: outputs, bit-identical resume, data parallelism, NaN stop, incompatible checkpoints, the CLI."""

import json
import math
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import jax
import numpy as np
import optax
import pytest
from flax import nnx

from jaxstyle import inference
from jaxstyle.models import ModelConfig
from jaxstyle.models.motion_generator import fit_prior
from jaxstyle.training import TrainingError, sharding, state, train
from jaxstyle.training.checkpoint import Checkpoints
from jaxstyle.training.feature_eval import feature_separation
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.loop import chunk_length
from jaxstyle.training.steps import check_ema, ema_weight, make_train_chunk, make_train_step, start_average
from tiny import tiny_config

REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture
def cache(tiny_cache):
    return tiny_cache


def _restore(workdir, step):
    ckpt = Checkpoints(workdir, read_only=True)
    try:
        return ckpt.manager.restore(step)
    finally:
        ckpt.close()


def test_training_writes_its_outputs_and_losses_fall(cache, tmp_path):
    config = tiny_config(cache, **{"train.num_steps": 30, "train.log_every": 10, "train.eval_every": 30,
                                   "train.checkpoint_every": 15})
    start = time.perf_counter()
    summary = train(config, tmp_path)
    elapsed = time.perf_counter() - start
    for name in ("config.json", "dataset.json", "train.txt", "val.txt", "skeleton.bvh", "metrics.jsonl",
                 "loss_curves.png", "train_summary.json"):
        assert (tmp_path / name).is_file(), name
    records = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    train_records = [r for r in records if "stylizer/recon" in r]
    assert [r["step"] for r in train_records] == [10, 20, 30]
    for key in ("stylizer/recon", "generator/recon"):
        assert train_records[-1][key] < train_records[0][key], key
    # each rate covers 10 steps of one interval, and an interval is no longer than the whole call
    assert all(10 / elapsed <= r["steps_per_sec"] < math.inf for r in train_records), (elapsed, train_records)
    evals = [r for r in records if "eval/style_ncm" in r]
    assert [r["step"] for r in evals] == [30]
    run = inference.load_run(tmp_path)  # the logged separation is that of the step-30 stylizer
    again = feature_separation(run.graphdefs["stylizer"], run.params["stylizer"], inference.load_dataset(run, str(cache)))
    assert evals[-1]["eval/style_ncm"] == again["style_ncm"] and evals[-1]["eval/action_ncm"] == again["action_ncm"]
    assert summary["step"] == 30 and summary["eval/action_ncm"] == again["action_ncm"]
    assert Checkpoints(tmp_path, read_only=True).all_steps() == [15, 30]
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["model"]["dim"] == 16 and saved["dataset"] == "synthetic"


def test_resume_is_bit_identical(tiny_run, two_step_run):
    straight, cache, resumed = tiny_run.workdir, tiny_run.cache, two_step_run  # straight: 4 steps
    assert Checkpoints(resumed, read_only=True).latest_step() == 2
    train(tiny_config(cache), resumed)  # same workdir: continues from step 2
    a, b = _restore(straight, 4), _restore(resumed, 4)
    leaves_a, leaves_b = jax.tree.leaves(a), jax.tree.leaves(b)
    assert len(leaves_a) == len(leaves_b) > 10
    for x, y in zip(leaves_a, leaves_b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_nan_loss_stops_training_and_keeps_the_last_good_checkpoint(cache, two_step_run, tmp_path):
    before = _restore(tmp_path, 2)
    config = tiny_config(cache, **{"train.num_steps": 8, "train.learning_rate": 1e30, "train.grad_clip": 0.0,
                                   "train.checkpoint_every": 100})
    with pytest.raises(TrainingError, match=r"step \d: the (loss term|gradient norm) '(generator|stylizer)/\w+' "
                                            r"is (nan|inf|-inf).*last good checkpoint \(step 2\) is intact"):
        train(config, tmp_path)
    assert Checkpoints(tmp_path, read_only=True).all_steps() == [2]
    after = _restore(tmp_path, 2)
    for x, y in zip(jax.tree.leaves(before), jax.tree.leaves(after)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_incompatible_config_is_refused_on_resume(cache, two_step_run, tmp_path):
    with pytest.raises(TrainingError, match=r"incompatible config: model.dim: 16 -> 32.*new --workdir"):
        train(tiny_config(cache, **{"train.num_steps": 4, "model.dim": 32}), tmp_path)


def test_a_run_from_before_an_option_existed_resumes_with_that_option_at_its_default(cache, two_step_run, tmp_path):
    path = tmp_path / "config.json"
    saved = json.loads(path.read_text())
    del saved["model"]["latent_prior"]  # as written before model.latent_prior was added
    path.write_text(json.dumps(saved))
    train(tiny_config(cache, **{"train.num_steps": 4}), tmp_path)
    assert Checkpoints(tmp_path, read_only=True).latest_step() == 4
    # A missing option counts as its default, not as whatever the new config says.
    path.write_text(json.dumps(saved))
    with pytest.raises(TrainingError, match=r"model.latent_prior: 'normal' -> 'fitted'"):
        train(tiny_config(cache, **{"train.num_steps": 6, "model.latent_prior": "fitted"}), tmp_path)


def test_batch_size_the_data_cannot_fill(cache, tmp_path):
    from jaxstyle.data import DataError
    with pytest.raises(DataError, match="multiple of 4"):
        train(tiny_config(cache, **{"train.batch_size": 6}), tmp_path)


def _batch(seed=0, b=8, t=8):
    rng = np.random.default_rng(seed)
    return {"motion": rng.normal(size=(b, t, 21, 3)).astype(np.float32),
            "mask": np.arange(t)[None] < rng.integers(4, t + 1, size=b)[:, None],
            "style": np.repeat(np.arange(b // 2), 2)[rng.permutation(b)].astype(np.int32) % 8,
            "action": (np.arange(b) % 3).astype(np.int32),
            "target": rng.normal(size=(b, t, 21, 3)).astype(np.float32),
            "target_valid": np.arange(b) % 3 != 0,
            "contacts": rng.random((b, t, 4)) < 0.5}


@pytest.mark.parametrize("branch", ["stylizer", "generator"])
def test_sharded_step_equals_single_device_step(branch):
    devices = jax.devices()
    if len(devices) < 2:
        pytest.skip("needs XLA_FLAGS=--xla_force_host_platform_device_count=2 (set by conftest.py)")
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    # Plain SGD: Adam turns gradients that are zero up to rounding into +-lr steps, which
    # would compare rounding noise rather than the sharded computation.
    tx = optax.sgd(0.05)
    loss_cfg = LossConfig(content_pre=1.0, style_swap=1.0, pair=1.0, style_cycle=1.0)  # every optional term on
    results = []
    for mesh in (sharding.make_mesh(devices[:1]), sharding.make_mesh(devices[:2])):
        graphdef, params = state.create(branch, cfg, 0)  # fresh: the step donates its inputs
        step = make_train_step(branch, graphdef, tx, loss_cfg)
        p = sharding.replicate(params, mesh)
        o = sharding.replicate(tx.init(params), mesh)
        with jax.set_mesh(mesh):
            batch = sharding.shard_batch(_batch(), mesh)
            if mesh.devices.size == 2:
                assert batch["motion"].addressable_shards[0].data.shape[0] == 4
            p, o, metrics = step(p, o, batch, jax.random.key(0))
            p, o, metrics = step(p, o, sharding.shard_batch(_batch(1), mesh), jax.random.key(1))
        results.append((jax.device_get(p), jax.device_get(metrics)))
    (p1, m1), (p2, m2) = results
    if branch == "stylizer":
        assert {"recon", "style_con", "content_con", "content_pre", "style_swap", "pair", "style_cycle"} <= set(m1)
    for a, b in zip(jax.tree.leaves(p1), jax.tree.leaves(p2)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=5e-5, rtol=1e-4)
    for k in m1:
        np.testing.assert_allclose(m1[k], m2[k], rtol=1e-5, atol=1e-6)


def test_a_chunk_of_steps_equals_the_single_steps_and_its_running_average_follows_them():
    """Steps 5, 6, 7 one by one, then as one chunk: the same weights and terms; and as one chunk with train.ema 0.45,
    where the old average keeps 6/15, 7/16 and then 0.45 of its weight and the steps stay the same.

    "The same" to float rounding: with XLA's fusion emitters (its default) they were equal bit for bit, but the
    suite's older emitters (conftest.py) fuse a loop's body differently from a lone step's. Adam's epsilon is 1 here:
    at its default, Adam turns the rounding of a gradient that should be zero into a whole step of the learning
    rate. The chunk run on the three batches in the other order must come out different (the check can fail)."""
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    tx, loss_cfg = optax.adam(1e-3, eps=1.0), LossConfig()
    stacked = jax.tree.map(lambda *x: np.stack(x), *[_batch(seed) for seed in range(3)])
    steps = np.arange(5, 8, dtype=np.int32)
    keeps = (6 / 15, 7 / 16, 0.45)
    singles, expected, graphdefs, plain, averaged = {}, {}, {}, {}, {}
    for branch in state.BRANCHES:
        graphdef, params = state.create(branch, cfg, 0)
        step, opt_state = make_train_step(branch, graphdef, tx, loss_cfg), tx.init(params)
        average = jax.device_get(params)
        for i, keep in enumerate(keeps):  # the average worked out by hand from the weights of each step
            key = jax.random.fold_in(state.branch_key(0, branch), int(steps[i]))
            params, opt_state, metrics = step(params, opt_state, jax.tree.map(lambda a: a[i], stacked), key)
            average = jax.tree.map(lambda a, p: keep * a + (1 - keep) * p, average, jax.device_get(params))
        singles[branch], expected[branch] = (jax.device_get(params), jax.device_get(metrics)), average
        graphdefs[branch], params = state.create(branch, cfg, 0)
        plain[branch] = {"params": params, "opt_state": tx.init(params)}
        params = state.create(branch, cfg, 0)[1]  # fresh buffers: the chunks donate their state
        averaged[branch] = {"params": params, "opt_state": tx.init(params), "ema": start_average(params)}
    chunk = make_train_chunk(graphdefs, tx, loss_cfg, seed=0)
    reordered = {b: {"params": p, "opt_state": tx.init(p)} for b in state.BRANCHES for p in [state.create(b, cfg, 0)[1]]}
    reordered, _ = chunk(reordered, jax.tree.map(lambda a: a[::-1], stacked), steps)
    plain, metrics = chunk(plain, stacked, steps)
    averaged, _ = make_train_chunk(graphdefs, tx, loss_cfg, seed=0, ema=0.45)(averaged, stacked, steps)
    for branch, (params, last) in singles.items():
        for a, b in zip(jax.tree.leaves(params), jax.tree.leaves(jax.device_get(plain[branch]["params"]))):
            np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-8)
        assert not all(np.allclose(b, a, rtol=1e-5, atol=1e-8) for a, b in
                       zip(jax.tree.leaves(params), jax.tree.leaves(jax.device_get(reordered[branch]["params"]))))
        for term, value in last.items():
            assert np.asarray(metrics[branch][term]).shape == (3,)
            np.testing.assert_allclose(np.asarray(metrics[branch][term])[-1], value, rtol=1e-5, atol=1e-7)
        got = jax.device_get(averaged[branch])
        for a, b in zip(jax.tree.leaves(params), jax.tree.leaves(got["params"])):
            np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-8)  # the steps are the ones without an average
        for a, b in zip(jax.tree.leaves(expected[branch]), jax.tree.leaves(got["ema"])):
            np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-7)
        assert any(not np.array_equal(a, b) for a, b in zip(jax.tree.leaves(got["ema"]),
                                                            jax.tree.leaves(got["params"])))


def test_the_average_keeps_train_ema_of_itself_once_past_the_first_steps():
    assert float(ema_weight(np.float32(0), 0.999)) == pytest.approx(0.1)
    assert float(ema_weight(np.float32(90), 0.999)) == pytest.approx(0.91)
    assert float(ema_weight(np.float32(100_000), 0.999)) == pytest.approx(0.999)
    assert check_ema(0.0) == 0.0
    for bad in (1.0, -0.1):
        with pytest.raises(ValueError, match=rf"train.ema is the running average's decay .*got {bad}"):
            check_ema(bad)


def test_a_bad_average_is_refused_before_any_work(cache, tmp_path):
    with pytest.raises(ValueError, match=r"train.ema .* got 1.5"):
        train(tiny_config(cache, **{"train.ema": 1.5}), tmp_path)
    assert not (tmp_path / "config.json").exists()


def test_an_average_switched_on_and_off_while_resuming_leaves_the_steps_alone(tiny_run, two_step_run, tmp_path):
    """Steps 0-1 without train.ema, 2-3 with it (it starts from the step-2 weights), 4-5 without."""
    from jaxstyle.training.run_files import RunError
    train(tiny_config(tiny_run.cache, **{"train.ema": 0.5}), tmp_path)
    assert Checkpoints(tmp_path, read_only=True).entries(4) == {b: {"params", "opt_state", "ema"}
                                                                 for b in state.BRANCHES}
    average, last = inference.load_run(tmp_path), inference.load_run(tmp_path, weights="last")
    straight = inference.load_run(tiny_run.workdir)  # 4 steps without an average
    assert (average.weights, last.weights, straight.weights) == ("average", "last", "last")
    for branch in state.BRANCHES:
        for a, b in zip(jax.tree.leaves(straight.params[branch]), jax.tree.leaves(last.params[branch])):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert any(not np.array_equal(a, b) for a, b in zip(jax.tree.leaves(average.params[branch]),
                                                            jax.tree.leaves(last.params[branch])))
    from jaxstyle import export
    export.export(tmp_path, tmp_path / "exported")  # the bundled-model form keeps what load_run used
    bundled = inference.load_pretrained(tmp_path / "exported")
    assert bundled.weights == "average"
    for branch in state.BRANCHES:
        for a, b in zip(jax.tree.leaves(average.params[branch]), jax.tree.leaves(bundled.params[branch])):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    train(tiny_config(tiny_run.cache, **{"train.num_steps": 6}), tmp_path)
    assert Checkpoints(tmp_path, read_only=True).entries(6) == {b: {"params", "opt_state"} for b in state.BRANCHES}
    assert inference.load_run(tmp_path).weights == "last"
    with pytest.raises(RunError, match="weights must be one of average, last, got 'mean'"):
        inference.load_run(tmp_path, weights="mean")


def test_chunk_length_divides_every_interval_and_the_start():
    config = tiny_config("unused", **{"train.num_steps": 800, "train.log_every": 100, "train.eval_every": 400,
                                      "train.checkpoint_every": 400})
    assert chunk_length(config.train, 0, evaluate=True) == 10
    assert chunk_length(config.train, 400, evaluate=True) == 10
    assert chunk_length(config.train, 12, evaluate=True) == 4          # resumed at step 12
    config.train.eval_every = 7
    assert chunk_length(config.train, 0, evaluate=True) == 1
    assert chunk_length(config.train, 0, evaluate=False) == 10         # no stylizer, no evaluation


def test_batch_size_not_divisible_by_devices():
    if len(jax.devices()) < 2:
        pytest.skip("needs two devices")
    with pytest.raises(ValueError, match="not divisible by the 2 devices"):
        sharding.check_batch_size(9, sharding.make_mesh())


def _run(args, env=None, timeout=240):
    full_env = {**os.environ, "JAXSTYLE_CACHE": os.environ.get("JAXSTYLE_CACHE", ""), **(env or {})}
    return subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout,
                          env=full_env)


def test_cli_rejects_a_misspelt_override():
    result = _run(["train.py", "--config", "configs/quickstart.py", "--config.train.nmu_steps=3"])
    assert result.returncode != 0
    assert "nmu_steps" in result.stderr


def test_cli_missing_data_folder_is_one_clear_message(tmp_path):
    result = _run(["train.py", "--config", "configs/xia.py", f"--config.data_dir={tmp_path / 'none'}",
                   f"--workdir={tmp_path / 'run'}"])
    assert result.returncode == 2
    assert "does not exist" in result.stderr and "Traceback" not in result.stderr


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_distributed_setting_is_off_auto_or_a_coordinator_with_the_process_count_and_id():
    from jaxstyle.training.distributed import parse
    assert parse("") is None and parse("auto") == {}
    assert parse("10.0.0.1:1234,4,3") == {"coordinator_address": "10.0.0.1:1234", "num_processes": 4,
                                          "process_id": 3}
    for bad in ("10.0.0.1:1234,4", "10.0.0.1:1234,4,4", "host,2,0", "10.0.0.1:1234,two,0"):
        with pytest.raises(ValueError, match="config.distributed="):
            parse(bad)


def test_checkpoint_entries_are_read_once_and_not_for_a_deleted_step(tmp_path):
    def tree(step, ema):
        w = {"w": np.ones(3, np.float32)}
        return {"step": np.asarray(step, np.int64),
                "stylizer": {"params": w, "opt_state": {"m": np.zeros(3, np.float32)}, **({"ema": w} if ema else {})}}
    ckpt = Checkpoints(tmp_path, keep=2)
    try:
        ckpt.save(1, tree(1, False))
        ckpt.save(2, tree(2, True))
        ckpt.manager.wait_until_finished()
        assert ckpt.entries(1) == {"stylizer": {"params", "opt_state"}}
        assert ckpt.entries(2) == {"stylizer": {"params", "opt_state", "ema"}}
        ckpt.save(3, tree(3, False))  # keeps 2: step 1 goes
        ckpt.manager.wait_until_finished()
        assert ckpt.all_steps() == [2, 3] and ckpt.entries(2) == {"stylizer": {"params", "opt_state", "ema"}}
        with pytest.raises(FileNotFoundError):
            ckpt.entries(1)
    finally:
        ckpt.close()


def test_a_run_trained_on_two_devices_loads_on_one(tiny_run):
    """A checkpoint saved sharded over two devices (a two-GPU machine) is read on a machine with one."""
    if len(jax.devices()) < 2:
        pytest.skip("needs two devices to train the run on")
    flags = os.environ.get("XLA_FLAGS", "").replace("device_count=2", "device_count=1")
    code = ("import sys, jax, numpy as np; from jaxstyle import inference; run = inference.load_run(sys.argv[1]); "
            "print(len(jax.devices()), run.step, repr(sum(float(np.abs(np.asarray(x)).sum()) "
            "for x in jax.tree.leaves(run.params))))")
    proc = subprocess.run([sys.executable, "-c", code, str(tiny_run.workdir)], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ, "XLA_FLAGS": flags}, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    here = inference.load_run(tiny_run.workdir)
    total = sum(float(np.abs(np.asarray(x)).sum()) for x in jax.tree.leaves(here.params))
    assert proc.stdout.split() == ["1", str(here.step), repr(total)]


def test_two_process_data_parallel_step_matches_one_process(tmp_path):
    """The multi-host path on one machine: two CPU processes joined by jax.distributed (gloo)."""
    port = _free_port()
    # one device per process, the other XLA flags of the suite kept
    flags = os.environ.get("XLA_FLAGS", "").replace("device_count=2", "device_count=1")
    env = {"XLA_FLAGS": flags if "device_count=1" in flags else flags + " --xla_force_host_platform_device_count=1",
           "JAX_PLATFORMS": "cpu"}
    worker = str(REPO / "tests" / "multihost_worker.py")
    procs = [subprocess.Popen([sys.executable, worker, f"127.0.0.1:{port}", "2", str(pid), str(tmp_path)],
                              cwd=REPO, env={**os.environ, **env}, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for pid in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    results = [np.load(tmp_path / f"params_{pid}.npy") for pid in range(2)]
    np.testing.assert_array_equal(results[0], results[1])
    # The same two-device step in this process (two fake devices).
    if len(jax.devices()) < 2:
        pytest.skip("needs two devices for the single-process reference")
    sys.path.insert(0, str(REPO / "tests"))
    from multihost_worker import one_step
    reference = one_step(sharding.make_mesh(jax.devices()[:2]))
    np.testing.assert_allclose(results[0], reference, rtol=1e-5, atol=1e-6)


# -- crash safety: SIGKILL a training process, rerun, end bit-identical ------------------------


def _train_process(workdir, cache, output=subprocess.DEVNULL):
    """train.py in a subprocess; it inherits the environment, the session's compilation cache with it."""
    return subprocess.Popen([sys.executable, "train.py", "--config", f"tests/tiny.py:{cache}",
                             "--config.train.num_steps=8", f"--workdir={workdir}"],
                            cwd=REPO, stdout=output, stderr=output, text=True)


def _kill_when(proc, ready, timeout=900):
    """SIGKILLs `proc` as soon as ready() holds (polled every millisecond); False if it ended first."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if ready():
            os.kill(proc.pid, signal.SIGKILL)
            proc.communicate()
            return True
        time.sleep(0.001)
    if proc.poll() is None:
        proc.kill()
        pytest.fail("the training process neither finished nor reached the point to kill it")
    assert proc.returncode == 0
    return False


def _complete_steps(workdir):
    folder = workdir / "checkpoints"
    return sorted(int(p.name) for p in folder.iterdir() if p.name.isdigit()) if folder.is_dir() else []


def _partial(workdir):
    """The temporary folders of checkpoints being written (or left half-written)."""
    folder = workdir / "checkpoints"
    return {p.name for p in folder.iterdir() if ".orbax-checkpoint-tmp" in p.name} if folder.is_dir() else set()


def test_sigkill_after_a_checkpoint_and_during_a_save_resumes_bit_identically(cache, tmp_path):
    straight, broken = tmp_path / "straight", tmp_path / "broken"
    train(tiny_config(cache, **{"train.num_steps": 8}), straight)
    # the processes read the programs the straight run compiled from the session's compilation cache
    assert _kill_when(_train_process(broken, cache), lambda: bool(_complete_steps(broken)))
    resumed_from = [max(_complete_steps(broken))]
    # During a save: killed while orbax still writes a checkpoint (its temporary folder exists).
    interrupted = False
    for _ in range(3):  # a save that finished between two polls is tried again on the next one
        before = _partial(broken)
        killed = _kill_when(_train_process(broken, cache), lambda: bool(_partial(broken) - before))
        if not killed:
            break
        resumed_from.append(max(_complete_steps(broken)))
        if _partial(broken) - before:  # the kill left a half-written checkpoint behind
            interrupted = True
            break
    assert interrupted, "no kill landed during a checkpoint save"
    proc = _train_process(broken, cache, output=subprocess.PIPE)
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err[-3000:]
    assert f"resumed from {broken.absolute() / 'checkpoints' / str(resumed_from[-1])} at step {resumed_from[-1]}" in err
    assert resumed_from[-1] < 8
    a, b = _restore(straight, 8), _restore(broken, 8)
    leaves_a, leaves_b = jax.tree.leaves(a), jax.tree.leaves(b)
    assert len(leaves_a) == len(leaves_b) > 10
    for x, y in zip(leaves_a, leaves_b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_action_frames_are_the_median_valid_frames_of_each_actions_training_windows():
    import types
    from jaxstyle.training import run_files
    ds = types.SimpleNamespace(
        actions=("walk", "punch", "kick"), train_indices=np.array([0, 1, 2, 3, 4, 6]),
        action=np.array([0, 0, 1, 1, 1, 2, 2]), lengths=np.array([32, 32, 20, 25, 22, 9, 32]))
    # window 5 (kick, 9 frames) is a validation window: the kick's training windows are full
    assert run_files.action_frames(ds) == {"walk": 32, "punch": 22, "kick": 32}
    ds.train_indices = np.array([0, 1])
    assert run_files.action_frames(ds) == {"walk": 32}  # no training window, no record


def test_progress_bar_only_on_a_terminal_and_when_asked(monkeypatch):
    import io

    from jaxstyle.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not Progress(5).shown  # a log file or pipe: no bar, and update/close do nothing
    Progress(5).update(2, "loss 1")
    monkeypatch.setattr(sys, "stderr", Terminal())
    assert not Progress(5, enabled=False).shown
    bar = Progress(5, initial=1, desc="replications", unit="replication")
    assert bar.shown
    bar.update(2, "loss 0.5")
    assert bar.bar.n == 3 and bar.bar.postfix == "loss 0.5"
    bar.close()
    assert "replications" in sys.stderr.getvalue() and "3/5" in sys.stderr.getvalue()


def test_fitted_latent_prior_is_written_at_every_checkpoint_and_changes_no_training(cache, tmp_path):
    settings = {"train.stylizer": False, "train.num_steps": 2, "train.checkpoint_every": 1, "train.log_every": 1}
    train(tiny_config(cache, **settings), tmp_path / "normal")
    train(tiny_config(cache, **settings, **{"model.latent_prior": "fitted"}), tmp_path / "fitted")
    run = inference.load_run(tmp_path / "fitted")
    ds = inference.load_dataset(run)
    model = state.merge(run.graphdefs["generator"], run.params["generator"])
    rows = ds.train_indices
    mean, log_var = nnx.jit(lambda mdl, x, m, a: mdl.encode(x, m, a))(  # jitted: one program, not op by op
        model, ds.normalize(ds.windows[rows]), ds.mask[rows], ds.action[rows])
    prior_mean, prior_scale = fit_prior(np.asarray(mean), np.asarray(log_var), ds.action[rows],
                                        model.cfg.num_actions)
    np.testing.assert_allclose(model.prior_mean[...], prior_mean, atol=1e-5)
    np.testing.assert_allclose(model.prior_scale[...], prior_scale, atol=1e-5)
    assert not np.allclose(prior_mean, 0.0)
    # Each checkpoint holds the fit of its own step.
    early = _restore(tmp_path / "fitted", 1)["generator"]["params"]
    assert not np.allclose(np.asarray(early["prior_mean"]["value"]), prior_mean)
    # No loss reads the prior: every other parameter trains exactly as with the paper's N(0, I).
    normal = inference.load_run(tmp_path / "normal").params["generator"]
    fitted = {k: v for k, v in nnx.to_flat_state(run.params["generator"]) if k[0] not in ("prior_mean", "prior_scale")}
    assert len(fitted) == len(list(nnx.to_flat_state(normal)))
    for k, v in nnx.to_flat_state(normal):
        np.testing.assert_array_equal(np.asarray(v[...]), np.asarray(fitted[k][...]), err_msg=str(k))


def test_a_checkpoint_from_before_the_stylizer_parts_restores_under_todays_names(tmp_path):
    """Parameters saved as style_table / style_classifier / path_map come back as style_code/... and path/linear,
    in the weights, their running average and Adam's moments alike."""
    from jaxstyle.models.stylizer import LEGACY_PATHS
    from jaxstyle.training.checkpoint import _moved
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, style_pool="prototype",
                      output_residual=True, path_transform=True)
    params = state.create("stylizer", cfg, 0)[1]
    tx = optax.chain(optax.clip_by_global_norm(1.0), optax.adam(1e-3))
    today = {"step": np.asarray(3, np.int64), "stylizer": {"params": params, "opt_state": tx.init(params),
                                                             "ema": params}}
    then = _moved(today, list(LEGACY_PATHS))
    assert {"style_table", "style_classifier"} <= set(then["stylizer"]["params"])
    assert "path_map" in then["stylizer"]["params"]["style_injector"]
    saved = Checkpoints(tmp_path)
    saved.save(3, then)
    saved.close()
    ckpt = Checkpoints(tmp_path, read_only=True)
    target = ckpt.restore_target(3, {"stylizer": {"params": params, "opt_state": tx.init(params)}})
    restored = ckpt.restore(3, target)
    ckpt.close()
    assert jax.tree.structure(restored["stylizer"]) == jax.tree.structure(today["stylizer"])
    for a, b in zip(jax.tree.leaves(today["stylizer"]), jax.tree.leaves(restored["stylizer"])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
