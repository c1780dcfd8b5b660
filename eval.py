"""Evaluates a trained run with the paper's protocol (Tables 1-5 layout).

    python eval.py --ckpt runs/quickstart
    python eval.py --ckpt runs/xia
    python eval.py --ckpt runs/ablation-full --compare runs/ablation-c runs/ablation-d

Trains the evaluator networks on the run's training split the first time (and
caches them), runs 20 replications, prints the tables, and writes
metrics.json, report.md and its pictures into the checkpoint directory.
With --compare, every checkpoint is evaluated (or its metrics.json reused)
and Welch's t-tests against the first are printed. Evaluation settings:
--config.replications=5, --config.stgcn.width=1.0, ... (see
jaxstyle/evaluation/config.py).
"""

import sys

from absl import app, flags, logging
from ml_collections import config_flags

from jaxstyle.evaluation.config import eval_config

_CKPT = flags.DEFINE_string("ckpt", None, "Run directory (the --workdir of train.py).")
_COMPARE = flags.DEFINE_multi_string("compare", [], "Other run directories to compare against --ckpt.")
_CONFIG = config_flags.DEFINE_config_dict("config", eval_config(), "Evaluation settings.", lock_config=True)
_DATA_DIR = flags.DEFINE_string("data_dir", None, "Where the run's data files are now, if they moved.")
_CACHE_DIR = flags.DEFINE_string("cache_dir", None, "Preprocessing and evaluator cache (default: the run's).")
_EVALUATORS = flags.DEFINE_string("evaluators", None, "Folder of trained evaluators to use or create.")
_FRESH = flags.DEFINE_bool("fresh", False, "Recompute even when a checkpoint's metrics.json is current.")
flags.mark_flags_as_required(["ckpt"])


def main(argv):
    if len(argv) > 1:
        extra = [a for a in argv[1:] if not a.startswith("-")]
        # absl leaves positional arguments: --compare takes one directory per flag.
        if extra:
            sys.exit(f"error: unexpected arguments {' '.join(extra)}; give each comparison its own "
                     "--compare DIR")
    from jaxstyle.data import DataError
    from jaxstyle.evaluation import report, runner
    from jaxstyle.training.run_files import RunError

    cfg = _CONFIG.value
    kwargs = dict(cache_dir=_CACHE_DIR.value, data_dir=_DATA_DIR.value, evaluators_dir=_EVALUATORS.value)
    try:
        base = runner.load_or_evaluate(_CKPT.value, cfg, reuse=not _FRESH.value, **kwargs)
        print(report.tables(base))
        t = base["seconds"]
        print("\nevaluators: " + ", ".join(f"{k} {100 * v['val_accuracy']:.1f} %" for k, v in base["evaluators"].items())
              + f" validation accuracy; time {t['total']:.0f} s (evaluators {t['evaluators']:.0f} s)")
        print(f"wrote {_CKPT.value}/metrics.json and {_CKPT.value}/report.md")
        if _COMPARE.value:
            others = [(d, runner.load_or_evaluate(d, cfg, reuse=not _FRESH.value, **kwargs)) for d in _COMPARE.value]
            print()
            print(report.comparison_tables(_CKPT.value, base, others))
    except (RunError, DataError, ValueError) as e:
        logging.error("%s", e)
        sys.exit(f"error: {e}")


if __name__ == "__main__":
    from jaxstyle.cli_flags import parse
    app.run(main, flags_parser=parse)
