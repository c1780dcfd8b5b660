"""What a run reports: log lines, metrics.jsonl and a loss-curve plot (the progress bar: jaxstyle.progress)."""

from __future__ import annotations

import json
import logging as pylogging
import pathlib
import time

from absl import logging


class MetricsWriter:
    """Appends one JSON object per line to <workdir>/metrics.jsonl (process 0 only)."""

    def __init__(self, workdir: pathlib.Path, enabled: bool = True):
        self.path = workdir / "metrics.jsonl"
        self.enabled = enabled

    def write(self, step: int, values: dict[str, float]) -> None:
        if not self.enabled:
            return
        record = {"step": int(step), "time": round(time.time(), 3), **{k: float(v) for k, v in values.items()}}
        with open(self.path, "a") as f:
            f.write(json.dumps(record) + "\n")

    def read(self) -> list[dict]:
        if not self.path.is_file():
            return []
        return [json.loads(line) for line in self.path.read_text().splitlines() if line.strip()]


def format_terms(values: dict[str, float]) -> str:
    """'generator: recon 0.123 kl 4.56 | stylizer: ...' from {'generator/recon': 0.123, ...}."""
    branches: dict[str, list[str]] = {}
    for key, value in values.items():
        if "/" not in key:
            continue
        branch, term = key.split("/", 1)
        if term == "grad_norm":
            continue
        branches.setdefault(branch, []).append(f"{term} {value:.4g}")
    return " | ".join(f"{b}: {' '.join(t)}" for b, t in branches.items())


class _DropLibraryInfo(pylogging.Filter):
    """Keeps the terminal readable: orbax's per-save INFO lines are dropped, warnings and errors kept."""

    def __init__(self, fragments: tuple[str, ...]):
        super().__init__()
        self.fragments = fragments

    def filter(self, record: pylogging.LogRecord) -> bool:
        if record.levelno >= pylogging.WARNING:
            return True
        return not any(f in record.pathname for f in self.fragments)


def quiet_libraries(fragments: tuple[str, ...] = ("/orbax/",)) -> None:
    """Drops INFO/DEBUG records logged from files whose path contains any of `fragments`."""
    handler = logging.get_absl_handler()
    if not any(isinstance(f, _DropLibraryInfo) for f in handler.filters):
        handler.addFilter(_DropLibraryInfo(fragments))


def plot_loss_curves(records: list[dict], path: pathlib.Path) -> None:
    """One panel per branch with every loss term over steps (log scale), plus the feature accuracy."""
    from jaxstyle.render import plt, save_figure

    train = [r for r in records if any("/" in k and not k.startswith("eval/") for k in r)]
    evals = [r for r in records if any(k.startswith("eval/") for k in r)]
    branches = sorted({k.split("/")[0] for r in train for k in r if "/" in k and not k.startswith("eval/")})
    panels = len(branches) + (1 if evals else 0)
    if not panels:
        return
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 3.5), squeeze=False)
    for ax, branch in zip(axes[0], branches):
        terms = sorted({k.split("/", 1)[1] for r in train for k in r if k.startswith(branch + "/")}
                       - {"grad_norm"})
        for term in terms:
            pts = [(r["step"], r[f"{branch}/{term}"]) for r in train if f"{branch}/{term}" in r]
            if pts and all(v > 0 for _, v in pts):
                ax.plot(*zip(*pts), label=term)
        ax.set_yscale("log")
        ax.set_title(branch)
        ax.set_xlabel("step")
        ax.legend(fontsize=7)
    if evals:
        ax = axes[0][-1]
        for key in sorted({k for r in evals for k in r if k.startswith("eval/")}):
            pts = [(r["step"], r[key]) for r in evals if key in r]
            ax.plot(*zip(*pts), marker="o", label=key[5:])
        ax.set_ylim(0, 1.02)
        ax.set_title("validation nearest-class-mean accuracy")
        ax.set_xlabel("step")
        ax.legend(fontsize=7)
    save_figure(fig, path, dpi=90)
