"""Trains the motion generator and the stylizer.

    python train.py --config configs/quickstart.py
    python train.py --config configs/xia.py --config.data_dir=../shared/data/xia [--workdir runs/xia]

Any config field can be overridden (--config.train.num_steps=500); a misspelt
field is rejected. The default workdir is runs/<config name>. Rerunning with
the same workdir resumes from its latest checkpoint. Kept short on purpose:
the work is done by jaxstyle.training.train.
"""

import os
import pathlib
import sys

from absl import app, flags, logging
from ml_collections import config_flags

_CONFIG = config_flags.DEFINE_config_file("config", None, "Config file, e.g. configs/xia.py.",
                                          lock_config=True)
_WORKDIR = flags.DEFINE_string("workdir", None, "Run directory (default: runs/<config name>).")
flags.mark_flags_as_required(["config"])


def default_workdir(config_path: str) -> str:
    """runs/<file stem>, with a ':arg' suffix of the config path as '-arg'."""
    path, _, arg = config_path.partition(":")
    name = pathlib.Path(path).stem + (f"-{arg.replace(',', '-')}" if arg else "")
    return os.path.join("runs", name)


def main(argv):
    del argv
    from jaxstyle.cli_flags import config_value
    config = config_value(_CONFIG)
    if config.distributed:
        from jaxstyle.training.distributed import initialize
        try:
            initialize(config.distributed)
        except ValueError as e:
            sys.exit(f"error: {e}")
    from jaxstyle.data import DataError
    from jaxstyle.training import TrainingError, train
    from jaxstyle.training.run_files import RunError

    workdir = _WORKDIR.value or default_workdir(config_flags.get_config_filename(flags.FLAGS["config"]))
    logging.info("workdir: %s", workdir)
    try:
        summary = train(config, workdir)
    except (DataError, TrainingError, RunError, ValueError) as e:
        logging.error("%s", e)
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    print(f"done: {workdir} (step {summary.get('step')})")


if __name__ == "__main__":
    from jaxstyle.cli_flags import parse
    app.run(main, flags_parser=parse)
