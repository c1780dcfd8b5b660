"""Shared test set-up: two fake CPU devices (set before JAX starts) and the real-data folders."""

import atexit
import fcntl
import os
import shutil
import tempfile

# Two fake CPU devices for the data-parallel tests, and the cheapest code generation: the tests run tiny
# programs, so compiling them takes most of the suite's time and running them little of it. LLVM's level 0
# halves the compile of the tiny train step; XLA's older emitters for fusions instead of its new ones cut
# the rest by a third. Eigen's matrix products and convolutions run on the calling thread: the two pytest-xdist
# workers already share the two cores (one test: 7 % less wall time beside a training job).
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2 --xla_backend_optimization_level=0 "
                      "--xla_cpu_use_fusion_emitters=false --xla_cpu_multi_thread_eigen=false")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("JAXSTYLE_XLA_CACHE", "off")  # tests leave the user's compilation cache alone
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    # ... and share one of their own, deleted at the end: the same programs built again by other tests,
    # the train.py / eval.py subprocesses and the other pytest-xdist worker (which inherits this
    # variable from the process that set it) are read back instead of compiled again
    _XLA_CACHE = tempfile.mkdtemp(prefix="jaxstyle-tests-xla-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _XLA_CACHE
    # every program, however quick to compile (JAX's default keeps only those over a second: at level 0
    # that is almost none of the tests' programs)
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")
    atexit.register(shutil.rmtree, _XLA_CACHE, True)

import pathlib  # noqa: E402
from typing import NamedTuple  # noqa: E402

import pytest  # noqa: E402

from jaxstyle import bvh  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"


def data_dir(name: str) -> pathlib.Path:
    """A folder of ../shared/data, or a skip with the reason when it is absent."""
    path = DATA / name
    if not path.is_dir() or not any(path.glob("*.bvh")):
        pytest.skip(f"real data folder {path} is absent (it lives beside the repository as ../shared/data)")
    return path


@pytest.fixture
def xia_dir() -> pathlib.Path:
    return data_dir("xia")


def all_real_bvh() -> list[pathlib.Path]:
    return sorted(DATA.glob("*/*.bvh")) if DATA.is_dir() else []


def scaled_segments(motion, legs: float, arms: float):
    """A Xia/CMU motion with longer or shorter legs (the root's path too) and arms (from the shoulder joints out)."""
    return bvh.scale_bones(motion, {"LeftUpLeg": legs, "RightUpLeg": legs, "LeftForeArm": arms,
                                    "RightForeArm": arms}, root_path=legs)


class TinyRun(NamedTuple):
    workdir: pathlib.Path
    cache: pathlib.Path


# -- set-ups built once for the whole session ----------------------------------------------------
# pytest-xdist's workers share the parent of their own temporary folders (``pytest-N/popen-gw0`` and
# ``pytest-N/popen-gw1``), so what the first worker builds there the other reads back: it waits on a file
# lock while the first builds, instead of building the same thing again at the same time.


def _shared_folder(tmp_path_factory) -> pathlib.Path:
    """The folder every worker of this session sees (the session's own temporary folder without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def _built_once(tmp_path_factory, name: str, build) -> pathlib.Path:
    """``<shared folder>/<name>``, made by ``build(path)`` in the first worker that asks for it.

    The marker of a finished build lies beside the folder (the folder holds only what `build` wrote); a
    folder without it (a build that failed) is built again.
    """
    root = _shared_folder(tmp_path_factory)
    path, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not done.exists():
            shutil.rmtree(path, ignore_errors=True)
            build(path)
            done.touch()
    return path


def copy_run(workdir: pathlib.Path, dest: pathlib.Path) -> pathlib.Path:
    """A copy of a run folder at `dest` (which may exist, empty), for a test that resumes or writes into it."""
    shutil.copytree(workdir, dest, dirs_exist_ok=True)
    return dest


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory) -> pathlib.Path:
    """One preprocessing cache for the session, shared by the workers: each tiny data set is built once
    and then read back (an entry is moved into place only when complete, so a worker never reads half)."""
    path = _shared_folder(tmp_path_factory) / "cache"
    path.mkdir(exist_ok=True)
    return path


def _trained(tmp_path_factory, tiny_cache, name: str, **overrides) -> pathlib.Path:
    def build(workdir):
        from jaxstyle.training import train
        from tiny import tiny_config
        train(tiny_config(tiny_cache, **overrides), workdir)
    return _built_once(tmp_path_factory, name, build)


@pytest.fixture(scope="session")
def tiny_run(tiny_cache, tmp_path_factory) -> TinyRun:
    """The tiny config trained once for the session (checkpoints at steps 2 and 4), shared by the workers:
    tests only read it. One that resumes it or writes into it (evaluating it writes its metrics.json)
    works on a copy (``copy_run``)."""
    return TinyRun(_trained(tmp_path_factory, tiny_cache, "tiny-run"), tiny_cache)


@pytest.fixture(scope="session")
def tiny_two_steps(tiny_cache, tmp_path_factory) -> pathlib.Path:
    """``tiny_config(tiny_cache, train.num_steps=2)`` trained once for the session (read-only: see
    ``two_step_run``)."""
    return _trained(tmp_path_factory, tiny_cache, "tiny-two-steps", **{"train.num_steps": 2})


@pytest.fixture
def two_step_run(tiny_two_steps, tmp_path) -> pathlib.Path:
    """``tmp_path`` holding a copy of the tiny config trained for two steps (checkpoint 2), as if the test
    had run ``train(tiny_config(tiny_cache, **{"train.num_steps": 2}), tmp_path)`` itself."""
    return copy_run(tiny_two_steps, tmp_path)


@pytest.fixture(scope="session")
def pretrained():
    """The bundled model (``inference.load_pretrained()``), loaded once for the session; tests only read it."""
    from jaxstyle import inference
    return inference.load_pretrained()


class CliResult(NamedTuple):
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys):
    """Runs the command line in this process (compiled functions are shared between tests)."""
    from jaxstyle.cli import main

    def run(*args) -> CliResult:
        capsys.readouterr()
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return CliResult(code, out.out, out.err)
    return run
