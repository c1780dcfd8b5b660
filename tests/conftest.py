"""Shared test set-up: two fake CPU devices (set before JAX starts) and the real-data folders."""

import atexit
import os
import shutil
import tempfile

# Two fake CPU devices for the data-parallel tests, and LLVM's cheapest code generation: the tests run
# tiny programs, so compiling them takes most of the suite's time and running them little of it
# (level 0 halves the compile of the tiny train step).
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2 --xla_backend_optimization_level=0")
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


class TinyRun(NamedTuple):
    workdir: pathlib.Path
    cache: pathlib.Path


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory) -> pathlib.Path:
    """One preprocessing cache for the session: each tiny data set is built once and then read back."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="session")
def tiny_run(tiny_cache, tmp_path_factory) -> TinyRun:
    """The tiny config trained once for the session (checkpoints at steps 2 and 4); tests only read it,
    except that evaluating it writes its metrics.json."""
    from jaxstyle.training import train
    from tiny import tiny_config
    workdir = tmp_path_factory.mktemp("tiny-run")
    train(tiny_config(tiny_cache), workdir)
    return TinyRun(workdir, tiny_cache)
