"""Evaluates trained runs with the paper's protocol (Tables 1-5 layout).

    python eval.py --ckpt runs/quickstart
    python eval.py --ckpt runs/xia
    python eval.py --ckpt runs/xia-s0,runs/xia-s1,runs/xia-s2
    python eval.py --ckpt runs/a-s0,runs/a-s1,runs/a-s2 --compare runs/b-s0,runs/b-s1,runs/b-s2
    python eval.py --ckpt runs/ablation-full --compare runs/ablation-c --compare runs/ablation-d

Trains the evaluator networks on the run's training split the first time (and caches them), runs 20
replications, prints the tables, and writes metrics.json, report.md and its pictures into each checkpoint
directory (or reuses a checkpoint's metrics.json when it is current).

--ckpt names one run or a group of runs of one config with other training seeds, comma-separated; a group's
tables give, for every figure, the mean over its runs of each run's mean, with the runs' own means. Each
--compare names another run or group, and Tables 3-4 test every metric against it: two groups of 2+ runs with
Welch's t over the runs (n = seeds: a claim about configs); two single checkpoints with the paired t over the
replications they share (labelled "between checkpoints": a claim about these checkpoints only). Every test of
the report is one family, corrected by Holm-Bonferroni. --markdown FILE also writes the printed tables there.
Evaluation settings: --config.replications=5, --config.stgcn.width=1.0, ... (see
jaxstyle/evaluation/config.py).
"""

import pathlib
import sys

from absl import app, flags, logging
from ml_collections import config_flags

from jaxstyle.evaluation.config import eval_config

_CKPT = flags.DEFINE_string("ckpt", None, "Run directory (the --workdir of train.py), or several, comma-separated: "
                                          "runs of one config with other training seeds.")
_COMPARE = flags.DEFINE_multi_string("compare", [], "Another run directory, or a comma-separated group, to compare "
                                                    "--ckpt against; one flag per run or group.")
_CONFIG = config_flags.DEFINE_config_dict("config", eval_config(), "Evaluation settings.", lock_config=True)
_DATA_DIR = flags.DEFINE_string("data_dir", None, "Where the run's data files are now, if they moved.")
_CACHE_DIR = flags.DEFINE_string("cache_dir", None, "Preprocessing and evaluator cache (default: the run's).")
_EVALUATORS = flags.DEFINE_string("evaluators", None, "Folder of trained evaluators to use or create.")
_FRESH = flags.DEFINE_bool("fresh", False, "Recompute even when a checkpoint's metrics.json is current.")
_MARKDOWN = flags.DEFINE_string("markdown", None, "Also write the printed tables, as markdown, to this file.")
flags.mark_flags_as_required(["ckpt"])


def group(text: str, flag: str) -> list[str]:
    """The run directories of a comma-separated --ckpt or --compare value."""
    dirs = [d.strip() for d in text.split(",") if d.strip()]
    if not dirs:
        raise ValueError(f"--{flag} {text!r}: names no run directory")
    if len(set(dirs)) < len(dirs):
        raise ValueError(f"--{flag} {text}: names a run twice")
    return dirs


def check_sizes(base: list[str], others: list[list[str]]) -> None:
    """Groups are compared with groups of 2+ runs (Welch's t over runs), single checkpoints with single checkpoints
    (the paired t over replications): refuse a comparison of one run against a group."""
    for other in others:
        if (len(base) == 1) != (len(other) == 1):
            raise ValueError(f"--ckpt names {len(base)} run(s) and --compare {','.join(other)} {len(other)}: "
                             "compare groups of 2+ training runs with each other, or single checkpoints")


def main(argv):
    if len(argv) > 1:
        extra = [a for a in argv[1:] if not a.startswith("-")]
        # absl leaves positional arguments: --compare takes one directory or group per flag.
        if extra:
            sys.exit(f"error: unexpected arguments {' '.join(extra)}; give each comparison its own "
                     "--compare DIR (or --compare DIR1,DIR2,DIR3 for a group of runs)")
    from jaxstyle.data import DataError
    from jaxstyle.evaluation import report, runner
    from jaxstyle.training.run_files import RunError

    cfg = _CONFIG.value
    kwargs = dict(cache_dir=_CACHE_DIR.value, data_dir=_DATA_DIR.value, evaluators_dir=_EVALUATORS.value)
    try:
        base_dirs = group(_CKPT.value, "ckpt")
        other_dirs = [group(text, "compare") for text in _COMPARE.value]
        check_sizes(base_dirs, other_dirs)

        def evaluated(dirs):
            return [(d, runner.load_or_evaluate(d, cfg, reuse=not _FRESH.value, **kwargs)) for d in dirs]

        base = evaluated(base_dirs)
        shown = base[0][1] if len(base) == 1 else report.group_results(base)
        print(report.tables(shown))
        for d, results in base:
            _print_run(d, results)
        others = [(",".join(dirs), evaluated(dirs)) for dirs in other_dirs]
        if others:
            print()
            print(report.comparison_tables(_CKPT.value, base, others))
        if _MARKDOWN.value:
            parts = [report.tables(shown, markdown=True)]
            parts += [report.comparison_tables(_CKPT.value, base, others, markdown=True)] * bool(others)
            pathlib.Path(_MARKDOWN.value).write_text("\n\n".join(parts) + "\n")
            print(f"wrote {_MARKDOWN.value}")
    except (RunError, DataError, ValueError) as e:
        logging.error("%s", e)
        sys.exit(f"error: {e}")


def _print_run(directory: str, results: dict) -> None:
    t = results["seconds"]
    print(f"\n{directory}: evaluators " + ", ".join(f"{k} {100 * v['val_accuracy']:.1f} %"
                                                 for k, v in results["evaluators"].items())
          + f" validation accuracy; time {t['total']:.0f} s (evaluators {t['evaluators']:.0f} s)")
    print(f"wrote {directory}/metrics.json and {directory}/report.md")


if __name__ == "__main__":
    from jaxstyle.cli_flags import parse
    app.run(main, flags_parser=parse)
