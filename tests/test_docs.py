"""Every Python block of docs/kinematics.md runs, in order, in one namespace, so the document cannot rot."""

import os
import re

import pytest

from conftest import REPO, data_dir

DOC = REPO / "docs" / "kinematics.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", DOC.read_text(), flags=re.S | re.M)


def test_the_document_has_its_blocks():
    assert len(BLOCKS) >= 6


@pytest.fixture(scope="module")
def namespace(tmp_path_factory):
    """One namespace for the blocks, run from a folder beside which ../shared/data is the captures' folder."""
    data_dir("cmu")
    root = tmp_path_factory.mktemp("docs")
    (root / "shared").symlink_to(REPO.parent / "shared")
    (root / "work").mkdir()
    before = os.getcwd()
    os.chdir(root / "work")
    yield {"__name__": "kinematics_md"}
    os.chdir(before)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_block_runs(index, namespace):
    if index and not namespace.get(f"_block_{index - 1}_ran"):
        pytest.skip(f"block {index - 1} did not run")
    exec(compile(BLOCKS[index], f"{DOC}:block {index}", "exec"), namespace)
    namespace[f"_block_{index}_ran"] = True
