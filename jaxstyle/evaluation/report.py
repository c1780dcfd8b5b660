"""Tables (terminal and markdown) and the plots of an evaluation."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

# (key, column title, shown as percent)
GENERATION_COLUMNS = (("fid", "FID (lower)", False), ("accuracy", "Accuracy %", True),
                      ("diversity", "Diversity (->real)", False), ("multimodality", "Multimodality (->real)", False),
                      ("sra", "SRA %", True))
TRANSFER_COLUMNS = (("cra", "CRA %", True), ("sra", "SRA %", True), ("fmd", "FMD (lower)", False))
GROUND_TRUTH_ROWS = (("transfer_mpjpe", "stylized vs ground truth"), ("no_transfer_mpjpe", "content unchanged vs ground truth"))


def cell(summary: dict[str, Any] | None, percent: bool) -> str:
    """'mean ± ci95'; 'n/a (reason)' where no replication gave a number; the failed ones counted."""
    if not summary:
        return "-"
    if summary.get("n", 0) == 0:
        return f"n/a ({summary.get('unavailable') or 'no value'})"
    scale = 100.0 if percent else 1.0
    text = f"{summary['mean'] * scale:.2f} ± {summary['ci95'] * scale:.2f}"
    if summary.get("failed"):
        text += f" ({summary['failed']} of {summary['replications']} replications failed)"
    return text


def _table(title: str, columns, rows: list[tuple[str, dict]], markdown: bool) -> str:
    body = [[name] + [cell(values.get(key), pct) for key, _, pct in columns] for name, values in rows]
    return _grid(title, ["Method"] + [c[1] for c in columns], body, markdown)


def _grid(title: str, header: list[str], body: list[list[str]], markdown: bool, note: str = "") -> str:
    """A markdown table, or a text grid of left-aligned columns; `note` (if any) goes under the title."""
    if markdown:
        lines = [f"**{title}**", ""] + [note, ""] * bool(note)
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in body])
    widths = [max(len(r[i]) for r in [header] + body) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([title] + [note] * bool(note) + [fmt.format(*header), "  ".join("-" * w for w in widths)]
                     + [fmt.format(*r) for r in body])


# Runs with a learned code per style (the prototype code) also get Table 2 with each reference's style named
# instead of read from the reference: ours, not the paper's protocol.
NAMED_ROW = "Ours, style named (not the paper's)"
NAMED_NOTE = ("  (style named: each pair's code is the run's learned code of the reference's style label, "
              "as `stylize --style-label` uses; the paper's protocol reads the code from the reference, row Ours)")


def tables(results: dict[str, Any], markdown: bool = False) -> str:
    """Table 1 (generation), Table 2 (style transfer) and, on synthetic data, the ground-truth error."""
    n = results["replications"]
    tag = " [SYNTHETIC DATA]" if results.get("synthetic") else ""
    out = []
    gen = results.get("generation")
    if gen:
        out.append(_table(f"Table 1 - action-conditioned stylized generation{tag} ({n} replications, "
                          "mean ± 1.96·σ/√n)", GENERATION_COLUMNS,
                          [("Real (GT1 vs GT2)", gen["real"]), ("Ours", gen["model"])], markdown))
    else:
        out.append("Table 1 - not available: this run has no trained generator (config.train.generator=False)")
    tr = results.get("transfer")
    if tr:
        strength = results.get("strength", 1.0)
        at = "" if strength == 1.0 else f", transfer strength {strength:g}"
        rows = [("Real", tr["real"]), ("No transfer (content unchanged)", tr["no_transfer"]), ("Ours", tr["model"])]
        if "named" in tr:
            rows.append((NAMED_ROW, tr["named"]))
        out.append(_table(f"Table 2 - style transfer on the validation split{tag} ({n} replications{at})",
                          TRANSFER_COLUMNS, rows, markdown))
        if "named" in tr:
            out.append(NAMED_NOTE)
    gt = results.get("ground_truth")
    if gt:
        h = results.get("height", float("nan"))
        title = (f"Ground-truth style transfer error [SYNTHETIC DATA] (mean per-joint position error, "
                 f"file units; skeleton height {h:.2f})")
        rows = [(name, cell(gt[key], False), cell(gt[key + "_rel_height"], True)) for key, name in GROUND_TRUTH_ROWS]
        if markdown:
            lines = [f"**{title}**", "", "| | error | % of height |", "|---|---|---|"]
            lines += [f"| {name} | {error} | {rel} |" for name, error, rel in rows]
        else:
            lines = [title] + [f"  {name:36s} {error:>16s}   ({rel} % of height)" for name, error, rel in rows]
        out.append("\n".join(lines))
    return "\n\n".join(out)


# What the t-tests compare: the evaluation's replications of two trained checkpoints, not two training runs.
SCOPE = ("The samples are each checkpoint's evaluation replications (new draws of motions, pairs and "
         "references), so p says these two checkpoints differ; it does not hold the spread between training "
         "runs of one config with other seeds, which can be larger (RESULTS.md).")


def comparison_tables(base_name: str, base: dict, others: list[tuple[str, dict]], markdown: bool = False) -> str:
    """Paper Tables 3-4 (Welch's t, df, p, Cohen's d, Bonferroni) and Table 5 (CRA/SRA per checkpoint)."""
    from jaxstyle.evaluation.statistics import finite_values, welch
    m = len(others)
    header = ["metric", "vs", "ours", "theirs", "t", "df", "p (unrounded)", "Cohen's d", f"p < {0.05 / m:.4g}"]
    rows = []
    for section, columns in (("generation", GENERATION_COLUMNS), ("transfer", TRANSFER_COLUMNS)):
        for key, title, pct in columns:
            a = ((base.get(section) or {}).get("model") or {}).get(key)
            if not a:
                continue
            for name, other in others:
                b = ((other.get(section) or {}).get("model") or {}).get(key)
                if not b:
                    continue
                va, vb = finite_values(a), finite_values(b)
                if len(va) < 2 or len(vb) < 2:
                    why = f"n/a (a t-test needs 2+ values on each side; {len(va)} and {len(vb)})"
                    rows.append([title, name, cell(a, pct), cell(b, pct), why, "-", "-", "-", "-"])
                    continue
                w = welch(va, vb, comparisons=m)
                rows.append([title, name, cell(a, pct), cell(b, pct), f"{w['t']:.3f}", f"{w['df']:.1f}",
                             repr(w["p"]), f"{w['cohens_d']:.3f}", "yes" if w["significant"] else "no"])
    title = (f"Tables 3-4 - {base_name} against {m} other checkpoint(s): two-sided Welch's t-test, "
             f"Bonferroni threshold 0.05/{m}")
    t5 = [(name, (res.get("transfer") or {}).get("model") or {}) for name, res in [(base_name, base)] + others]
    real = (base.get("transfer") or {}).get("real")
    if real:
        t5 = [("Real", real)] + t5
    return "\n\n".join([_grid(title, header, rows, markdown, SCOPE),
                        _table("Table 5 layout - CRA and SRA per checkpoint", TRANSFER_COLUMNS[:2], t5, markdown)])


# ----------------------------------------------------------------------------
# Plots


def plot_replications(results: dict[str, Any], path: pathlib.Path) -> None:
    """Per-replication values of every metric, model beside real."""
    from jaxstyle.render import plt, save_figure
    panels = []
    for section, columns in (("generation", GENERATION_COLUMNS), ("transfer", TRANSFER_COLUMNS)):
        block = results.get(section)
        if not block:
            continue
        for key, title, _ in columns:
            if key in block["model"]:
                panels.append((f"{section}: {title}", {k: v[key] for k, v in block.items() if key in v}))
    if not panels:
        return
    cols = min(4, len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for ax, (title, series) in zip(axes.ravel(), panels):
        for i, (name, summary) in enumerate(series.items()):
            values = np.asarray([np.nan if x is None else x for x in summary["values"]], np.float64)
            ax.scatter(np.full(len(values), i) + np.linspace(-0.15, 0.15, len(values)), values, s=8)
            if summary.get("n", len(values)) > 0:
                ax.errorbar([i], [summary["mean"]], yerr=[summary["ci95"]], color="k", capsize=4)
            else:
                ax.text(i, 0.5, "n/a", transform=ax.get_xaxis_transform(), ha="center", fontsize=7)
        ax.set_xticks(range(len(series)))
        ax.set_xticklabels(list(series), fontsize=7)
        ax.set_title(title, fontsize=8)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    save_figure(fig, path, dpi=90)


def plot_confusion(matrix: np.ndarray, labels: list[str], title: str, path: pathlib.Path) -> None:
    from jaxstyle.render import plt, save_figure
    m = np.asarray(matrix, float)
    rows = m / np.maximum(m.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(0.6 * len(labels) + 2, 0.6 * len(labels) + 1.5))
    ax.imshow(rows, vmin=0, vmax=1, cmap="Blues")
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(labels)))
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_xlabel("predicted")
    ax.set_ylabel("target")
    for i in range(len(labels)):
        for j in range(len(labels)):
            if m[i, j]:
                ax.text(j, i, f"{rows[i, j]:.2f}", ha="center", va="center", fontsize=6,
                        color="white" if rows[i, j] > 0.5 else "black")
    ax.set_title(title, fontsize=9)
    save_figure(fig, path, dpi=90)


def markdown_report(results: dict[str, Any], images: dict[str, str]) -> str:
    """The report.md text."""
    ev = results["evaluators"]
    weights = ", the running average of its weights" if results.get("weights") == "average" else ""
    lines = [f"# Evaluation of {results['checkpoint']} (step {results['step']}{weights})", ""]
    if results.get("synthetic"):
        lines += ["**SYNTHETIC DATA**: this run was trained and evaluated on the embedded procedural dataset, "
                  "not on motion capture.", ""]
    lines += [f"Dataset `{results['dataset']}` (cache key `{results['dataset_key']}`), "
              f"{results['train_windows']} training and {results['val_windows']} validation windows; "
              f"{results['replications']} replications (seeds 0..{results['replications'] - 1}).", "",
              "Evaluators (trained by this project on the training split; accuracy on the validation split; "
              f"ST-GCN width {results.get('stgcn_width', '?')} on every backend):", ""]
    for name, e in ev.items():
        lines.append(f"- `{name}`: validation accuracy {100 * e['val_accuracy']:.1f} % "
                     f"(training {100 * e['train_accuracy']:.1f} %), {e['dir']}")
    lines += ["", tables(results, markdown=True), "",
              "The ± is 1.96·σ/√n with σ the standard deviation over replications (Action2Motion). "
              "ACTOR's tables print 1.96·variance instead; both are in metrics.json "
              "(`ci95`, `actor_1.96var`).", ""]
    for key, caption in (("replications", "Per-replication values"), ("confusion_cra", "CRA confusion matrix"),
                         ("confusion_sra", "SRA confusion matrix"), ("examples", "Stylized motions")):
        if key in images:
            lines += [f"## {caption}", "", f"![{caption}]({images[key]})", ""]
    lines += ["## Protocol", "",
              "Generation: per replication, GT1 and GT2 are two independent draws of "
              f"{results.get('generation_samples', '?')} training windows; one motion is "
              "generated per GT1 window (same action and length) and stylized with a random training window "
              "of the same style. FID, Diversity (200 pairs) and Multimodality (20 pairs per action) use the "
              "GRU classifier's 30-d features; Accuracy its predictions; the real row's FID is FID(GT1, GT2).",
              "",
              "Style transfer: per replication, up to "
              f"{results['transfer_contents']} validation windows as content, each with a validation "
              "reference of every style; CRA and SRA from the ST-GCN classifiers; FMD is the FID of the action "
              "ST-GCN's features against the real validation windows. FID and FMD are n/a, with the reason, where "
              "a side has no more samples than feature dimensions (a singular covariance); a replication whose "
              "square root is not real within the tolerance counts as failed.", ""]
    return "\n".join(lines)
