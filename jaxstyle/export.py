"""Turns a training run into the bundled model: ``python -m jaxstyle.export --ckpt RUN_DIR [--step N] [--out DIR]``.

Writes into DIR (default: this package's ``jaxstyle/pretrained``, the model ``jaxstyle stylize`` uses without
``--ckpt``) ``params.npz`` (every trained branch's parameters, float32, no optimizer state), ``card.json`` (config,
data, split, standardisation, step, project version, config changes from the defaults, validation figures) and
``skeleton.bvh`` (the training skeleton at rest). ``jaxstyle.inference.load_pretrained(DIR)`` reads it back.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pathlib
import sys
import tempfile
from typing import Any

import numpy as np

from jaxstyle import bvh, inference, retarget, skeleton, transfer
from jaxstyle.config import base_config
from jaxstyle.training.run_files import RunError, config_differences

CARD_FORMAT = 1


def project_version() -> str:
    """The installed jaxstyle version (from the package metadata)."""
    from importlib import metadata
    try:
        return metadata.version("jaxstyle")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def rest_skeleton(template: bvh.Motion) -> bvh.Motion:
    """One frame of `template`'s skeleton with every joint at rest, the lowest foot point at y = 0."""
    rest = np.zeros((1, template.num_joints, 4))
    rest[..., 0] = 1.0
    motion = template.with_animation(rest, np.zeros((1, 3)))
    floor = retarget.model_positions(motion)[:, list(skeleton.FOOT_JOINTS), 1].min()
    return template.with_animation(rest, np.array([[0.0, -floor, 0.0]]))


def validation_figures(workdir: pathlib.Path, step: int) -> dict[str, Any]:
    """What the run recorded about its state at `step`: metrics.jsonl's values, eval.py's tables."""
    figures: dict[str, Any] = {}
    log = workdir / "metrics.jsonl"
    if log.is_file():
        for line in log.read_text().splitlines():
            record = json.loads(line) if line.strip() else {}
            if record.get("step") == step:
                figures.update({k: v for k, v in record.items() if k != "step"})
    evaluated = workdir / "metrics.json"
    if evaluated.is_file():
        results = json.loads(evaluated.read_text())
        if results.get("step") == step:
            figures["eval.py"] = {k: v for k, v in results.items()
                                  if k not in ("confusion", "replications", "checkpoint")}
            for evaluator in figures["eval.py"].get("evaluators", {}).values():
                evaluator.pop("dir", None)  # a folder of the machine that evaluated: not shipped
    return figures


def card(run, workdir: pathlib.Path, params: dict[str, np.ndarray], note: str) -> dict[str, Any]:
    """The card of an exported run (everything ``load_pretrained`` and a reader need to know)."""
    return {
        "format": CARD_FORMAT,
        "note": note,
        "project_version": project_version(),
        "source_run": os.fspath(workdir),
        "step": run.step,
        "weights": run.weights,  # "average": the run's running average of the weights (train.ema)
        "config_changes_from_defaults": config_differences(base_config(), run.config),
        "validation": validation_figures(workdir, run.step),
        "parameters": {"count": int(sum(a.size for a in params.values())),
                       "branches": sorted(run.params)},
        "config": run.config.to_dict(),
        "dataset": run.info,  # the run's dataset.json: files, split, labels, standardisation
    }


def export(ckpt: str | os.PathLike, out: str | os.PathLike, step: int | None = None,
           note: str = "") -> dict[str, Any]:
    """Writes params.npz, card.json and skeleton.bvh of a run into `out`; returns the card."""
    workdir = pathlib.Path(ckpt)
    run = inference.load_run(workdir, step)
    params = {k: v.astype(np.float32) for k, v in inference.flat_params(run.params).items()}
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".export-", dir=out) as tmp:
        staged = pathlib.Path(tmp)
        np.savez_compressed(staged / inference.PARAMS_FILE, **params)
        bvh.write(staged / inference.SKELETON_FILE, rest_skeleton(transfer.load_clip_template(run)))
        description = card(run, workdir, params, note)
        digest = hashlib.sha256((staged / inference.PARAMS_FILE).read_bytes()).hexdigest()
        description["parameters"].update(file=inference.PARAMS_FILE, sha256=digest,
                                         bytes=(staged / inference.PARAMS_FILE).stat().st_size)
        (staged / inference.CARD_FILE).write_text(json.dumps(description, indent=1) + "\n")
        for name in (inference.PARAMS_FILE, inference.SKELETON_FILE, inference.CARD_FILE):
            os.replace(staged / name, out / name)
    return description


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m jaxstyle.export", description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", required=True, help="run directory written by train.py")
    p.add_argument("--step", type=int, default=None, help="checkpoint step (default: the latest)")
    p.add_argument("--out", default=None, help=f"output folder (default: {inference.pretrained_dir()})")
    p.add_argument("--note", default="", help="a line for the card, e.g. how the run was trained")
    args = p.parse_args(argv)
    try:
        description = export(args.ckpt, args.out or inference.pretrained_dir(), args.step, args.note)
    except (RunError, bvh.BVHError, retarget.MappingError, transfer.TransferError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    size = description["parameters"]["bytes"] / 2 ** 20
    print(f"exported {args.ckpt} (step {description['step']}, {description['parameters']['count']} parameters, "
          f"{size:.1f} MiB) to {args.out or inference.pretrained_dir()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
