"""Tables (terminal and markdown) and the plots of an evaluation."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from jaxstyle.evaluation import independent
from jaxstyle.evaluation.protocol import merge_tallies, row_strength

# (key, column title, shown as percent)
GENERATION_COLUMNS = (("fid", "FID (lower)", False), ("kid", "KID (lower)", False), ("accuracy", "Accuracy %", True),
                      ("diversity", "Diversity (->real)", False), ("multimodality", "Multimodality (->real)", False),
                      ("sra", "SRA %", True))
TRANSFER_COLUMNS = (("cra", "CRA %", True), ("sra", "SRA %", True), ("fmd", "FMD (lower)", False),
                    ("kid", "KID (lower)", False), ("skate_ratio", "Foot-skate ratio (GMD)", False))
GROUND_TRUTH_ROWS = (("transfer_mpjpe", "stylized vs ground truth"), ("no_transfer_mpjpe", "content unchanged vs ground truth"))
# (row key, row title) of Tables 1 and 2
GENERATION_ROWS = (("real", "Real, training windows (GT1 vs GT2; the field's convention)"),
                   ("model", "Ours, against training windows"),
                   ("real_heldout", "Real, held-out validation windows (GT1 vs GT2)"),
                   ("model_heldout", "Ours, against validation windows (validation references)"))
# Runs with a learned code per style (the prototype code) also get Table 2 with each reference's style named
# instead of read from the reference: ours, not the paper's protocol.
NAMED_ROW = "Ours, style named (not the paper's)"
TRANSFER_ROWS = (("real", "Real (FMD, KID: one half of the contents vs the other)"),
                 ("no_transfer", "No transfer (content unchanged)"), ("model", "Ours"), ("named", NAMED_ROW),
                 ("references", "Style references (real)"))
NAMED_NOTE = ("  (style named: each pair's code is the run's learned code of the reference's style label, "
              "as `stylize --style-label` uses; the paper's protocol reads the code from the reference, row Ours)")
INTERVAL = "mean ± 1.96·σ/√n, σ the population standard deviation (Action2Motion)"
# The rows a comparison tests: (section, row or None for the section itself, the reading's name)
COMPARED = (("generation", "model", "Table 1, training windows"), ("generation", "model_heldout", "Table 1, held out"),
            ("transfer", "model", "Table 2"), ("ground_truth", None, "ground truth"))


def cell(summary: dict[str, Any] | None, percent: bool, per_run: bool = False) -> str:
    """'mean ± ci95'; 'n/a (reason)' where no replication (or run) gave a number; the failed ones counted;
    with `per_run`, the values themselves after it."""
    if not summary:
        return "-"
    if summary.get("n", 0) == 0:
        return f"n/a ({summary.get('unavailable') or 'no value'})"
    scale = 100.0 if percent else 1.0
    text = f"{summary['mean'] * scale:.2f} ± {summary['ci95'] * scale:.2f}"
    if per_run:
        text += " [" + " / ".join("n/a" if v is None else f"{v * scale:.2f}" for v in summary["values"]) + "]"
    if summary.get("failed"):
        text += f" ({summary['failed']} of {summary['replications']} {'runs' if per_run else 'replications'} failed)"
    return text


def _table(title: str, columns, rows: list[tuple[str, dict]], markdown: bool, per_run: bool = False) -> str:
    body = [[name] + [cell(values.get(key), pct, per_run) for key, _, pct in columns] for name, values in rows]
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


def _samples(results: dict[str, Any]) -> str:
    """What a table's ± is over: the replications of one run, or the runs of a group."""
    if results.get("runs"):
        return (f"{len(results['runs'])} training runs, each the mean of its {results['replications']} replications; "
                f"{INTERVAL} over the runs; [the runs' own means]")
    return f"{results['replications']} replications, {INTERVAL}"


def transfer_rows(tr: dict[str, Any]) -> list[tuple[str, str]]:
    """Table 2's (row key, title) present in `tr`, the extra strengths' rows (``protocol.strength_row``) after Ours."""
    extra = sorted((k for k in tr if row_strength(k)), key=lambda k: float(row_strength(k)))
    rows = []
    for key, title in TRANSFER_ROWS:
        if key in tr:
            rows.append((key, title))
        if key == "model":
            rows += [(k, f"Ours, strength {row_strength(k)} (not the paper's)") for k in extra]
    return rows


def tables(results: dict[str, Any], markdown: bool = False) -> str:
    """Table 1 (generation), Table 2 (style transfer) and, on synthetic data, the ground-truth error; of one run's
    results or of a group's (``group_results``)."""
    tag = " [SYNTHETIC DATA]" if results.get("synthetic") else ""
    per_run = bool(results.get("runs"))
    out = []
    gen = results.get("generation")
    if gen:
        rows = [(title, gen[key]) for key, title in GENERATION_ROWS if key in gen]
        out.append(_table(f"Table 1 - action-conditioned stylized generation{tag} ({_samples(results)})",
                          GENERATION_COLUMNS, rows, markdown, per_run))
    else:
        out.append("Table 1 - not available: this run has no trained generator (config.train.generator=False)")
    tr = results.get("transfer")
    if tr:
        strength = results.get("strength", 1.0)
        at = "" if strength == 1.0 else f", transfer strength {strength:g}"
        rows = [(title, tr[key]) for key, title in transfer_rows(tr)]
        out.append(_table(f"Table 2 - style transfer on the validation split{tag} ({_samples(results)}{at})",
                          TRANSFER_COLUMNS, rows, markdown, per_run))
        if "named" in tr:
            out.append(NAMED_NOTE)
        if results.get("transfer_by_action"):
            out.append(by_action_table(results, markdown))
    gt = results.get("ground_truth")
    if gt:
        out.append(_ground_truth_table(results, gt, markdown, per_run))
    if results.get("independent"):
        out.append(independent_table(results["independent"], markdown))
    return "\n\n".join(out)


INDEPENDENT_NOTE = ("A hand-feature nearest-class-mean judge fitted on the real training windows (no learned weights) "
                    "names each motion's action; physical statistics (jaxstyle.evaluation.independent) of the real "
                    "training windows / the generated motions, in body heights: lift = the lowest joint over the "
                    "window's lowest point, skate = a planted foot's speed (/s), bounce = the root height's SD, "
                    "speed = the root's (/s).")


BY_ACTION_NOTE = ("CRA and SRA % of the pairs whose content is of the action, pooled (hits over pairs) over the "
                  "replications{runs}; 'contents': the distinct content windows and clips behind them (a clip's "
                  "windows overlap, so clips count the independent samples){own}.")


def by_action_table(results: dict[str, Any], markdown: bool = False) -> str:
    """Table 2 by content action (``protocol.action_tally``): each row's CRA and SRA per action, with the counts."""
    pooled, per_run = results["transfer_by_action"], results.get("transfer_by_action_runs")
    order = [k for k, _ in transfer_rows(results.get("transfer") or {}) if k not in ("real", "references")]
    rows = [k for k in order if any(k in e for e in pooled.values())]
    short = {"no_transfer": "no transfer", "model": "Ours", "named": "style named"}
    header = ["content action", "contents: windows (clips)", "pairs"] + [
        short.get(k, f"strength {row_strength(k)}") + ": CRA / SRA %" for k in rows]

    def pct(hits, n):
        return f"{100 * hits / n:.1f}" if n else "n/a"

    def cell_of(entry, row, runs):
        got = entry.get(row)
        if not got:
            return "-"
        text = f"{pct(got['cra'], got['pairs'])} / {pct(got['sra'], got['pairs'])}"
        if runs:
            own = [r.get(row) for r in runs]
            text += " [" + " / ".join("-" if o is None else pct(o["sra"], o["pairs"]) for o in own) + "]"
        return text

    body = []
    for action, entry in pooled.items():
        runs = [r.get(action) or {} for r in per_run] if per_run else None
        clips = {w.rsplit("@", 1)[0] for w in entry["windows"]}
        body.append([action, f"{len(entry['windows'])} ({len(clips)})", str(entry["pairs"])]
                    + [cell_of(entry, k, runs) for k in rows])
    note = BY_ACTION_NOTE.format(runs=f" and the {len(per_run)} runs (their validation splits)" if per_run else "",
                                 own="; [the runs' own SRA]" if per_run else "")
    return _grid("Table 2 by content action", header, body, markdown, note)


def independent_table(check: dict[str, Any], markdown: bool = False) -> str:
    """The independent check of generation (``protocol.independent_check``), a row per action."""
    header = ["action", "real val. recognised", "generated recognised"] + [
        f"{k} real / gen." for k in independent.PHYSICAL]

    def share(c):
        return f"{c['recognised']}/{c['n']}" + (f" ({100 * c['recognised'] / c['n']:.0f} %)" if c["n"] else "")

    def pair(a, b):
        return " / ".join("n/a" if v is None else f"{v:.3f}" for v in (a, b))

    body = [[name, share(row["real"]), share(row["generated"])]
            + [pair(row["physical"]["real"][k], row["physical"]["generated"][k])
               for k in independent.PHYSICAL] for name, row in check.items()]
    return _grid("Independent check of generation", header, body, markdown, INDEPENDENT_NOTE)


def _ground_truth_table(results: dict[str, Any], gt: dict[str, Any], markdown: bool, per_run: bool) -> str:
    h = results.get("height", float("nan"))
    title = (f"Ground-truth style transfer error [SYNTHETIC DATA] (mean per-joint position error, "
             f"file units; skeleton height {h:.2f}; {_samples(results)})")
    rows = [(name, cell(gt[key], False, per_run), cell(gt[key + "_rel_height"], True, per_run))
            for key, name in GROUND_TRUTH_ROWS]
    if markdown:
        lines = [f"**{title}**", "", "| | error | % of height |", "|---|---|---|"]
        lines += [f"| {name} | {error} | {rel} |" for name, error, rel in rows]
    else:
        lines = [title] + [f"  {name:36s} {error:>16s}   ({rel} % of height)" for name, error, rel in rows]
    return "\n".join(lines)


# ----------------------------------------------------------------------------
# Groups of runs and their comparison


def _entry(results: dict[str, Any], section: str, row: str | None, key: str) -> dict[str, Any] | None:
    """A run's summary of metric `key` in `section` (its `row`, or the section itself when None), or None."""
    block = results.get(section) or {}
    block = block if row is None else block.get(row) or {}
    return block.get(key)


def run_means(runs: list[tuple[str, dict]], section: str, row: str | None, key: str) -> dict[str, Any] | None:
    """The summary over `runs` of each run's figure (its mean over its replications) of one metric, its 'values' the
    runs' figures (None where a run has none); None where no run has the metric."""
    from jaxstyle.evaluation.metrics import Unavailable
    from jaxstyle.evaluation.statistics import summarize
    entries = [_entry(res, section, row, key) for _, res in runs]
    if all(e is None for e in entries):
        return None
    figures = [None if e is None else (e["mean"] if e.get("n") else Unavailable(e.get("unavailable") or "no value"))
               for e in entries]
    return {**summarize(figures), "values": [f if isinstance(f, float) else None for f in figures]}


def group_results(runs: list[tuple[str, dict]]) -> dict[str, Any]:
    """A results dict of a group of runs (of one config, other training seeds) for ``tables``: every figure the
    summary over the runs of each run's mean."""
    first = runs[0][1]
    out = {k: first[k] for k in ("synthetic", "height", "strength", "replications") if k in first}
    out["runs"] = [name for name, _ in runs]
    for section in ("generation", "transfer"):
        blocks = [res.get(section) or {} for _, res in runs]
        rows = sorted({row for block in blocks for row in block})
        grouped = {}
        for row in rows:
            keys = sorted({key for block in blocks for key in block.get(row) or {}})
            grouped[row] = {key: run_means(runs, section, row, key) for key in keys}
        out[section] = grouped or None
    tallies = [res.get("transfer_by_action") for _, res in runs]
    if all(tallies):
        actions = first.get("actions") or list(dict.fromkeys(a for t in tallies for a in t))
        out["transfer_by_action"] = merge_tallies(tallies, actions)
        out["transfer_by_action_runs"] = tallies
    keys = sorted({key for _, res in runs for key in res.get("ground_truth") or {}})
    out["ground_truth"] = {key: run_means(runs, "ground_truth", None, key) for key in keys} or None
    return out


def _columns(section: str):
    """The metrics a comparison tests in `section` (of the ground truth, the stylized result's error alone: doing
    nothing scores the same for every run)."""
    if section == "ground_truth":
        return [(key, title, False) for key, title in GROUND_TRUTH_ROWS[:1]]
    return GENERATION_COLUMNS if section == "generation" else TRANSFER_COLUMNS


def compare(a: list[tuple[str, dict]], b: list[tuple[str, dict]], section: str, row: str | None,
            key: str) -> dict[str, Any] | str | None:
    """The test of one metric between group `a` and group `b`: a dict of statistics (with 'label'), the reason it
    cannot be made, or None where neither side has the metric.

    Two single checkpoints of one dataset and split: the paired t over the replications both have a number for (the
    same seeds draw the same windows), "between checkpoints". Two groups of 2+ runs: Welch's t over the runs' figures (each run's mean), n = runs.
    """
    from jaxstyle.evaluation import statistics
    if len(a) == 1 and len(b) == 1:
        ea, eb = _entry(a[0][1], section, row, key), _entry(b[0][1], section, row, key)
        if ea is None and eb is None:
            return None
        if a[0][1].get("dataset_key") != b[0][1].get("dataset_key"):
            return "n/a (evaluated on other data or splits: their replications draw other windows, no pairs)"
        va, vb = (ea or {}).get("values", []), (eb or {}).get("values", [])
        shared = [(x, y) for x, y in zip(va, vb) if x is not None and y is not None]
        if len(shared) < 2:
            return f"n/a (a paired test needs 2+ replications with a value on both sides; {len(shared)})"
        out = statistics.paired([x for x, _ in shared], [y for _, y in shared])
        return {**out, "label": f"paired t, between checkpoints ({len(shared)} shared replications)"}
    if len(a) < 2 or len(b) < 2:
        return (f"n/a ({len(a)} against {len(b)} runs: compare groups of 2+ training runs, or two single "
                "checkpoints)")
    sa, sb = run_means(a, section, row, key), run_means(b, section, row, key)
    if sa is None and sb is None:
        return None
    va, vb = [[v for v in (s or {}).get("values", []) if v is not None] for s in (sa, sb)]
    if len(va) < 2 or len(vb) < 2:
        return f"n/a (Welch's t over runs needs 2+ runs with a value on each side; {len(va)} and {len(vb)})"
    return {**statistics.welch(va, vb), "label": f"Welch's t over training runs ({len(va)} and {len(vb)} runs)"}


SCOPE_CHECKPOINTS = ("Between checkpoints: the samples are the evaluation replications of two trained checkpoints "
                     "on the same seeds (the same windows, pairs and references), paired; p says these two "
                     "checkpoints differ, not their configs: the spread between training runs of one config with "
                     "other seeds can be larger. Compare groups of runs (eval.py --ckpt A1,A2,A3 --compare "
                     "B1,B2,B3) for a claim about configs.")
SCOPE_RUNS = ("Between configs: one value per training run (its mean over the replications), Welch's t over the "
              "runs, n = the runs of each group.")


def comparison_tables(base_name: str, base: list[tuple[str, dict]], others: list[tuple[str, list[tuple[str, dict]]]],
                      markdown: bool = False, alpha: float = 0.05) -> str:
    """Paper Tables 3-4 (the tests of every metric of every compared reading against each other group, one family
    corrected by Holm-Bonferroni, with Cohen's d) and Table 5 (CRA/SRA per run)."""
    from jaxstyle.evaluation.statistics import holm
    rows, tests = [], []
    for section, row, reading in COMPARED:
        for key, title, pct in _columns(section):
            for name, group in others:
                test = compare(base, group, section, row, key)
                if test is None:
                    continue
                per_run = len(base) > 1 or len(group) > 1
                ours = cell(_side(base, section, row, key), pct, per_run)
                theirs = cell(_side(group, section, row, key), pct, per_run)
                rows.append([title, reading, name, ours, theirs, test])
                if isinstance(test, dict):
                    tests.append(test)
    adjusted, rejected = holm([t["p"] for t in tests], alpha)
    for t, p_adj, rej in zip(tests, adjusted, rejected):
        t["holm_p"], t["significant"] = p_adj, rej
    body = [r[:5] + _test_cells(r[5]) for r in rows]
    header = ["metric", "reading", "vs", "ours", "theirs", "test", "t", "df", "p (unrounded)", "Holm p",
              "Cohen's d", f"Holm p <= {alpha:g}"]
    kinds = {"paired" if isinstance(r[5], dict) and r[5]["test"] == "paired" else "welch"
             for r in rows if isinstance(r[5], dict)}
    note = " ".join([SCOPE_CHECKPOINTS] * ("paired" in kinds) + [SCOPE_RUNS] * ("welch" in kinds))
    title = (f"Tables 3-4 - {base_name} ({_group_size(base)}) against {len(others)} other(s): two-sided tests, "
             f"Holm-Bonferroni over all {len(tests)} tests of this report (every metric x reading x comparison) "
             f"at {alpha:g}; Cohen's d with the df-weighted pooled SD")
    t5 = [(name, (res.get("transfer") or {}).get("model") or {}) for name, res in base]
    t5 += [(run, (res.get("transfer") or {}).get("model") or {}) for _, group in others for run, res in group]
    real = (base[0][1].get("transfer") or {}).get("real")
    if real:
        t5 = [("Real", real)] + t5
    return "\n\n".join([_grid(title, header, body, markdown, note),
                        _table("Table 5 layout - CRA and SRA per checkpoint", TRANSFER_COLUMNS[:2], t5, markdown)])


def _side(group: list[tuple[str, dict]], section: str, row: str | None, key: str) -> dict | None:
    return _entry(group[0][1], section, row, key) if len(group) == 1 else run_means(group, section, row, key)


def _group_size(group: list[tuple[str, dict]]) -> str:
    return "1 checkpoint" if len(group) == 1 else f"{len(group)} runs"


def _test_cells(test: dict[str, Any] | str) -> list[str]:
    if isinstance(test, str):
        return [test] + ["-"] * 6
    return [test["label"], f"{test['t']:.3f}", f"{test['df']:.1f}", repr(test["p"]), repr(test["holm_p"]),
            f"{test['cohens_d']:.3f}", "yes" if test["significant"] else "no"]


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
              "The ± is 1.96·σ/√n with σ the population standard deviation (ddof 0) over the n replications "
              "(Action2Motion's formula). ACTOR's tables print 1.96·variance instead; both are in metrics.json "
              "(`ci95`, `actor_1.96var`).", ""]
    for key, caption in (("replications", "Per-replication values"), ("confusion_cra", "CRA confusion matrix"),
                         ("confusion_sra", "SRA confusion matrix"), ("examples", "Stylized motions")):
        if key in images:
            lines += [f"## {caption}", "", f"![{caption}]({images[key]})", ""]
    lines += ["## Protocol", "",
              "Generation, in two readings per replication. On training windows (the field's convention, as "
              "Action2Motion; the evaluators were trained on these windows): GT1 and GT2 are two disjoint random "
              f"halves of {results.get('generation_samples', '?')} training windows each; one motion is generated "
              "per GT1 window (same action and length) and stylized with a random training window of the same "
              "style. Held out: the same on the validation split, GT1 and GT2 "
              f"{results.get('generation_samples_heldout', '?')} validation windows each and the style references "
              "from validation. FID, KID, Diversity (200 pairs) and Multimodality (20 pairs per action) use the GRU "
              "classifier's 30-d features; Accuracy its predictions; the real rows' FID and KID are GT1's against "
              "GT2.",
              "",
              "Style transfer: per replication, up to "
              f"{results['transfer_contents']} validation windows as content, each with a validation "
              "reference of every style; CRA and SRA from the ST-GCN classifiers; FMD and KID of the action "
              "ST-GCN's features against the real validation contents (the real row: one random half of the "
              "contents against the other). The foot-skate ratio is the GMD evaluation code's "
              "(`jaxstyle/contacts.py`: the share of steps on which a toe below 0.05 m moves faster than 0.5 m/s, "
              "in body heights), of the results, the contents and the references. FID and FMD are n/a, with the "
              "reason, where a side has no more samples than feature dimensions (a singular covariance); a "
              "replication whose square root is not real within the tolerance counts as failed. KID (the unbiased "
              "MMD² with the kernel (x·y/d + 1)³, Bińkowski et al. 2018) has no small-sample bias, so it is given "
              "where FID and FMD are n/a; a single estimate can be negative.", ""]
    return "\n".join(lines)
