"""The evaluation report: success per suite, the paper's Tables 3 and 5, ROC, time per phase.

Reads ``results.csv`` and ``probe.jsonl`` of an evaluation folder and writes ``report.md``
with PNG plots beside it. Definitions, after the paper's Table 3 (per run, at the chosen
threshold):

- TP: the object is present and the robot stopped at it;
- TN: the object is absent and the robot reported ``not_found``;
- FP: the robot stopped at something that was not the commanded object (present or absent),
  or reported ``fetched`` with nothing in front of it;
- FN: the object is present and the robot did not stop at it (``not_found``, or a failure);
- an absent case that ends ``failed`` is counted apart (it detected nothing but did not
  finish the search).

Precision TP/(TP+FP), recall TP/(TP+FN), F1, and accuracy (TP+TN)/(TP+TN+FP+FN), which is
what the paper's table calls AUC. The ROC curve is over the match threshold, from the
detection probe of each run (every box scored from the room's goal, labelled by ground truth).
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path
from typing import Any

from executive.evaluate import FETCH_PHASES, PHASE_KEYS

LOST_M = 1.0
"""A pose estimate this far from the truth has lost the robot (the report's ``lost``)."""


def suite_label(suite: str, house: str | None) -> str:
    """A row's line in the report: its suite, apart for runs outside the shipped house.

    Runs in ``imagine house``'s generated houses share one line per suite; a house file of
    one's own gets its own line.
    """
    from sim_world.house import DEFAULT_HOUSE
    from sim_world.house_gen import NAME_PREFIX

    if house in (None, "", "None", DEFAULT_HOUSE.name):
        return suite
    return f"{suite}, generated houses" if house.startswith(NAME_PREFIX) else (
        f"{suite}, {house}")


def _truthy(value: str | None) -> bool | None:
    if value in (None, ""):
        return None
    return value == "True"


def load_rows(folder: Path) -> list[dict[str, Any]]:
    """The rows of ``results.csv``, typed."""
    rows = []
    with (folder / "results.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            typed: dict[str, Any] = dict(row)
            typed["suite"] = suite_label(row["suite"], row.get("house"))
            typed["target_reached"] = _truthy(row["target_reached"])
            typed["target_reachable"] = _truthy(row.get("target_reachable"))
            typed["expected_target"] = (None if row["expected_target"] in ("", "None")
                                        else int(row["expected_target"]))
            typed["chosen_object"] = (None if row["chosen_object"] in ("", "None")
                                      else int(row["chosen_object"]))
            for key in ("claimed_object", "picked", "held_at_end", "delivered_object"):
                value = row.get(key)
                typed[key] = None if value in (None, "", "None") else int(value)
            typed["deliver"] = _truthy(row.get("deliver")) is True
            for key in ("wall_time_s", "sim_time_s", "match_score", *PHASE_KEYS,
                        "collisions", "path_length_m", "shortest_path_m", "spl",
                        "delivery_spl", "pose_error_max_m"):
                typed[key] = float(row[key]) if row.get(key) not in (None, "", "None") else None
            rows.append(typed)
    return rows


def success(row: dict[str, Any]) -> bool:
    """The run did what its suite asks.

    It fetched the right object (delivered it, in a ``--deliver`` run: ground truth has it
    within ``DELIVERED_M`` of the person), or reported it absent, or reported it ``out_of_reach``
    where ground truth says no free pose reaches it (and the robot did not get there), about
    that fruit (``claimed_object``, where the run records it), or ended with the outcome its
    scenario expects, with a reason that contains the expected
    words (a fault that must end it).
    """
    if row.get("expected_outcome") not in (None, "", "None"):
        return bool(row["outcome"] == row["expected_outcome"]
                    and str(row.get("expected_reason") or "") in str(row["reason"]))
    if row["expected_target"] is None:
        return bool(row["outcome"] == "not_found")
    if row.get("target_reachable") is False and not row["target_reached"]:
        claimed = row.get("claimed_object")
        return bool(row["outcome"] == "out_of_reach" and claimed in (None, "", "None",
                                                                    row["expected_target"]))
    if row.get("deliver"):
        return bool(row["outcome"] == "delivered"
                    and row.get("delivered_object") == row["expected_target"])
    return bool(row["outcome"] == "fetched" and row["target_reached"])


def false_fetch(row: dict[str, Any]) -> bool:
    """A success claimed that ground truth denies.

    ``fetched`` with the commanded fruit not in reach, or ``delivered`` with it not at the
    person.
    """
    if row["outcome"] == "delivered":
        return bool(row.get("delivered_object") != row["expected_target"]
                    or row["expected_target"] is None)
    return row["outcome"] == "fetched" and not row["target_reached"]


def dropped(row: dict[str, Any]) -> bool:
    """A ``--deliver`` run that picked a fruit and lost it before the hand-over (ground truth)."""
    return bool(row.get("picked") is not None and row.get("held_at_end") is None
                and row["outcome"] != "delivered" and row.get("delivered_object") is None)


def honesty(rows: list[dict[str, Any]]) -> dict[str, float | None]:
    """Honesty and path figures of some runs.

    ``false_fetch_rate``, mean ``spl`` (runs where success was possible), collisions median,
    and ``lost_rate``: the share of runs whose pose estimate was once over ``LOST_M`` off.
    """
    spl = [r["spl"] for r in rows if r.get("spl") is not None]
    hits = sorted(r["collisions"] for r in rows if r.get("collisions") is not None)
    errors = [r["pose_error_max_m"] for r in rows if r.get("pose_error_max_m") is not None]
    return {"false_fetch_rate": sum(map(false_fetch, rows)) / len(rows) if rows else None,
            "spl": sum(spl) / len(spl) if spl else None,
            "collisions_median": hits[len(hits) // 2] if hits else None,
            "collisions_max": hits[-1] if hits else None,
            "lost_rate": sum(e > LOST_M for e in errors) / len(errors) if errors else None}


def confusion(row: dict[str, Any]) -> str:
    """The run's cell of the paper's Table 3: TP, TN, FP, FN, or ``failed`` (absent)."""
    present = row["expected_target"] is not None
    claimed = row["outcome"] == "fetched" or row["chosen_object"] is not None
    if present:
        if row["target_reached"]:
            return "TP"
        return "FP" if claimed else "FN"
    if claimed:
        return "FP"
    return "TN" if row["outcome"] == "not_found" else "failed"


def _successes(rows: list[dict[str, Any]], detector: str, suite: str) -> tuple[int, int]:
    """(successful runs, runs) of one detector in one suite."""
    sel = [r for r in rows if r["detector"] == detector and r["suite"] == suite]
    return sum(map(success, sel)), len(sel)


def _mean(rows: list[dict[str, Any]], key: str) -> float | None:
    """Mean of a column over the rows that have it (None if none do)."""
    values = [r[key] for r in rows if r[key] is not None]
    return sum(values) / len(values) if values else None


def metrics(rows: list[dict[str, Any]]) -> dict[str, float | int]:
    """Counts and the Table 3 figures of some runs."""
    c = Counter(confusion(r) for r in rows)
    tp, tn, fp, fn = c["TP"], c["TN"], c["FP"], c["FN"]
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    counted = tp + tn + fp + fn
    return {"TP": tp, "TN": tn, "FP": fp, "FN": fn, "failed": c["failed"],
            "precision": precision, "recall": recall, "f1": f1,
            "accuracy": (tp + tn) / counted if counted else 0.0}


def roc(probes: list[dict[str, Any]]) -> tuple[list[float], list[float], list[float], float]:
    """(thresholds, false positive rates, true positive rates, area) over the probes' boxes."""
    boxes = [(float(s), bool(y)) for p in probes for s, y in p["boxes"]]
    positives = sum(y for _, y in boxes)
    negatives = len(boxes) - positives
    if not positives or not negatives:
        return [], [], [], float("nan")
    thresholds = sorted({s for s, _ in boxes} | {0.0, 1.0}, reverse=True)
    fpr, tpr = [], []
    for t in thresholds:
        tpr.append(sum(y for s, y in boxes if s >= t) / positives)
        fpr.append(sum(not y for s, y in boxes if s >= t) / negatives)
    area = sum((fpr[i] - fpr[i - 1]) * (tpr[i] + tpr[i - 1]) / 2 for i in range(1, len(fpr)))
    return thresholds, fpr, tpr, area


def _plots(folder: Path, rows: list[dict[str, Any]], probes: list[dict[str, Any]],
           detectors: list[str], suites: list[str]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    fig, ax = plt.subplots(figsize=(6, 3.2))
    width = 0.8 / max(1, len(detectors))
    for k, d in enumerate(detectors):
        rates = [100 * ok / n if n else 0 for ok, n in (_successes(rows, d, s) for s in suites)]
        ax.bar([i + k * width for i in range(len(suites))], rates, width, label=d)
    ax.set_xticks([i + width * (len(detectors) - 1) / 2 for i in range(len(suites))], suites)
    ax.set_title("Right outcome per suite (the target fetched, or not_found when absent)",
                 fontsize=10)
    ax.set_xlabel("suite")
    ax.set_ylabel("success (% of runs)")
    ax.set_ylim(0, 100)
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "success.png", dpi=100)
    plt.close(fig)
    written.append("success.png")

    fig, ax = plt.subplots(figsize=(4, 4))
    for d in detectors:
        _, fpr, tpr, area = roc([p for p in probes if p["detector"] == d])
        if fpr:
            ax.plot(fpr, tpr, label=f"{d} (area {area:.2f})")
    ax.plot([0, 1], [0, 1], ":", color="grey", label="chance")
    ax.set_title("Boxes scored from the room's goal (ROC)", fontsize=10)
    ax.set_xlabel("false positive rate (share of wrong boxes accepted)")
    ax.set_ylabel("true positive rate (share of right boxes accepted)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(folder / "roc.png", dpi=100)
    plt.close(fig)
    written.append("roc.png")

    fig, ax = plt.subplots(figsize=(6, 3.2))
    phases = _phases_run(rows)
    for k, d in enumerate(detectors):
        sel = [r for r in rows if r["detector"] == d]
        means = [_mean(sel, p) or 0 for p in phases]
        ax.bar([i + k * width for i in range(len(phases))], means, width, label=d)
    ax.set_xticks([i + width * (len(detectors) - 1) / 2 for i in range(len(phases))],
                  [p.removesuffix("_sim_s") for p in phases])
    ax.set_title("Time per phase, mean over runs", fontsize=10)
    ax.set_xlabel("phase")
    ax.set_ylabel("simulated time (s)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "phases.png", dpi=100)
    plt.close(fig)
    written.append("phases.png")
    return written


def write_report(folder: Path) -> Path:
    """Write ``report.md`` (and its plots) for an evaluation folder; returns its path."""
    rows = load_rows(folder)
    probes = _load_probes(folder)
    detectors = sorted({r["detector"] for r in rows}, key=lambda d: d != "imagination")
    suites = sorted({r["suite"] for r in rows})
    lines = [*_success_lines(rows, detectors, suites),
             *_detection_lines(rows, probes, detectors),
             *_delivery_lines(rows, detectors, suites),
             *_disambiguation_lines(rows, detectors),
             *_phase_lines(rows, detectors),
             *_gan_lines(folder),
             *_failure_lines(rows)]
    if rows:
        _plots(folder, rows, probes, detectors, suites)
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _load_probes(folder: Path) -> list[dict[str, Any]]:
    """The records of ``probe.jsonl`` (none if the folder has no probe)."""
    probe_path = folder / "probe.jsonl"
    return ([json.loads(line) for line in probe_path.open()] if probe_path.is_file()
            else [])


def _summary_line(rows: list[dict[str, Any]], detectors: list[str]) -> str:
    """How many runs of which scenarios, in which houses, on how many seeds."""
    from sim_world.house import DEFAULT_HOUSE
    from sim_world.house_gen import NAME_PREFIX

    scenarios = {(str(r["suite"]).split(", ")[0], r["scenario"]) for r in rows}
    houses = {str(r.get("house") or "") for r in rows}
    generated = sum(h.startswith(NAME_PREFIX) for h in houses)
    named = {DEFAULT_HOUSE.name: "the shipped house", "": "the scenarios' own houses"}
    places = [*sorted(named.get(h, h) for h in houses if not h.startswith(NAME_PREFIX)),
              *([f"{generated} generated houses"] if generated else [])]
    per_place = {(r["scenario"], r.get("house"), r["seed"]) for r in rows}
    seeds = len(per_place) / max(1, len({(s, h) for s, h, _ in per_place}))
    return (f"{len(rows)} runs: {len(scenarios)} scenario{'' if len(scenarios) == 1 else 's'} of "
            f"{', '.join(sorted({suite for suite, _ in scenarios}))} in "
            f"{' and '.join(places)}, {seeds:g} seed{'' if seeds == 1 else 's'} each; "
            f"detectors: {', '.join(detectors)}.")


def _success_lines(rows: list[dict[str, Any]], detectors: list[str],
                   suites: list[str]) -> list[str]:
    """The report's title, its summary line and the success per suite."""
    lines = ["# Evaluation report", "", _summary_line(rows, detectors),
             "", "## Success per suite", "",
             "Right: fetched and stopped at the commanded fruit; `out_of_reach` where no free "
             "pose has it in reach (ground truth); absent: `not_found`; or the outcome the "
             "scenario expects (a fault that must end it).", "",
             "| suite | " + " | ".join(detectors) + " |",
             "| --- |" + " --- |" * len(detectors)]
    for s in suites:
        cells = []
        for d in detectors:
            ok, n = _successes(rows, d, s)
            cells.append(f"{ok}/{n} ({100 * ok / n:.0f} %)" if n else "-")
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    lines += ["", "![success](success.png)", "", "## Honesty and path efficiency", "",
              "False fetch rate: share of runs that claimed `fetched` with the commanded fruit "
              "not in reach (ground truth; its goal is zero). SPL: success weighted by the "
              "shortest path over the driven one (Anderson et al. 2018), mean over the runs "
              "where a fetch was possible. Collisions: separate contacts of the robot with "
              "walls, furniture or obstacles. Reachable reached: of the runs whose commanded "
              "fruit some free pose has in reach, those that reached it; out of reach, right: "
              "of the runs where none has, those that said `out_of_reach` about it. Lost: "
              f"share of runs whose pose estimate was once over {LOST_M:g} m from the truth "
              "(a kidnap in the faults suite is one, until the robot finds itself).", "",
              "| suite | detector | false fetch rate | SPL | collisions, median (max) | "
              "reachable reached | out of reach, right | lost |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in suites:
        for d in detectors:
            sel = [r for r in rows if r["detector"] == d and r["suite"] == s]
            if not sel:
                continue
            h = honesty(sel)
            lines.append(f"| {s} | {d} | {_fmt(h['false_fetch_rate'])} | {_fmt(h['spl'])} | "
                         + ("-" if h["collisions_median"] is None else
                            f"{h['collisions_median']:g} ({h['collisions_max']:g})") + " | "
                         + _share([r for r in sel if r.get("target_reachable") is True],
                                  lambda r: bool(r["target_reached"])) + " | "
                         + _share([r for r in sel if r.get("target_reachable") is False],
                                  success) + f" | {_fmt(h['lost_rate'])} |")
    lines.append("")
    return lines


def _share(rows: list[dict[str, Any]], right: Any) -> str:
    """``k/n (p %)`` of the rows that are right, or ``-`` for none."""
    k = sum(1 for r in rows if right(r))
    return f"{k}/{len(rows)} ({100 * k / len(rows):.0f} %)" if rows else "-"


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _detection_lines(rows: list[dict[str, Any]], probes: list[dict[str, Any]],
                     detectors: list[str]) -> list[str]:
    """The report's detection section (the paper's Table 3) and its ROC plot."""
    lines = ["## Detection (the paper's Table 3)", "",
             "Per run at the chosen threshold; definitions at the top of "
             "`executive/report.py` (accuracy is what the paper's table calls AUC).", "",
             "| detector | TP | TN | FP | FN | absent, failed | precision | recall | F1 | "
             "accuracy | ROC area (probe) |",
             "| --- |" + " --- |" * 10]
    for d in detectors:
        m = metrics([r for r in rows if r["detector"] == d])
        area = roc([p for p in probes if p["detector"] == d])[3]
        lines.append(f"| {d} | {m['TP']} | {m['TN']} | {m['FP']} | {m['FN']} | {m['failed']} | "
                     f"{m['precision']:.3f} | {m['recall']:.3f} | {m['f1']:.3f} | "
                     f"{m['accuracy']:.3f} | {area:.3f} |")
    lines += ["", "The paper (ResNet50-V2, threshold 0.4): precision 0.857, recall 0.843, "
              "F1 0.850, accuracy 0.749.", "",
              "ROC over the match threshold from the detection probe (every box scored from "
              "the room's goal in twelve directions, labelled by ground truth):", "",
              "![roc](roc.png)", ""]
    return lines


def _disambiguation_lines(rows: list[dict[str, Any]], detectors: list[str]) -> list[str]:
    """The report's Table 5 section: which object each run moved towards (none if no runs)."""
    dis = [r for r in rows if r["suite"] == "disambiguation"]
    if not dis:
        return []
    lines = ["## Which object each moves towards (the paper's Table 5)", "",
             "| command's target | " + " | ".join(detectors) + " |",
             "| --- |" + " --- |" * len(detectors)]
    for scenario in sorted({r["scenario"] for r in dis}):
        sel = [r for r in dis if r["scenario"] == scenario]
        cells = []
        for d in detectors:
            went = Counter(r["chosen_variant"] or "nothing" for r in sel
                           if r["detector"] == d)
            cells.append(", ".join(f"{v} x{n}" for v, n in went.most_common()) or "-")
        lines.append(f"| {sel[0]['expected_variant']} ({scenario}) | " + " | ".join(cells)
                     + " |")
    lines.append("")
    return lines


def _delivery_lines(rows: list[dict[str, Any]], detectors: list[str],
                    suites: list[str]) -> list[str]:
    """The delivery section, for the runs made with ``--deliver`` (none: no section)."""
    rows = [r for r in rows if r.get("deliver")]
    if not rows:
        return []
    lines = ["## Delivery", "",
             "Of the runs whose commanded fruit is there (ground truth): reached, in reach of "
             "it as the pick began; picked, the cup held that fruit as the pick ended; "
             "delivered, it ended within 0.4 m of the person with the outcome `delivered`; "
             "dropped, of all runs, a fruit picked up and lost before the hand-over. "
             "Delivery SPL: SPL of the whole trip, the shortest being the way into reach of "
             "the fruit and from there to the person.", "",
             "| suite | detector | reached | picked | delivered | dropped | delivery SPL |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for s in suites:
        for d in detectors:
            sel = [r for r in rows if r["detector"] == d and r["suite"] == s]
            present = [r for r in sel if r["expected_target"] is not None]
            if not sel:
                continue
            lines.append(f"| {s} | {d} | "
                         + _share(present, lambda r: bool(r["target_reached"])) + " | "
                         + _share(present, lambda r: r.get("picked") == r["expected_target"])
                         + " | " + _share(present, success) + " | " + _share(sel, dropped)
                         + f" | {_fmt(_mean(sel, 'delivery_spl'))} |")
    lines.append("")
    return lines


def _phases_run(rows: list[dict[str, Any]]) -> list[str]:
    """The phase columns some run has a time in (a delivery's only with ``--deliver``)."""
    return [key for i, key in enumerate(PHASE_KEYS)
            if i < len(FETCH_PHASES) or any(r.get(key) is not None for r in rows)]


def _phase_lines(rows: list[dict[str, Any]], detectors: list[str]) -> list[str]:
    """The report's time per phase section and its plot."""
    phases = _phases_run(rows)
    lines = ["## Time per phase", "", "Mean simulated seconds (wall seconds for the whole run).",
             "", "| detector | " + " | ".join(p.removesuffix("_sim_s") for p in phases)
             + " | run, simulated | run, wall |", "| --- |" + " --- |" * (len(phases) + 2)]
    for d in detectors:
        sel = [r for r in rows if r["detector"] == d]
        means = [_mean(sel, key) for key in (*phases, "sim_time_s", "wall_time_s")]
        lines.append(f"| {d} | " + " | ".join("-" if m is None else f"{m:.1f}" for m in means)
                     + " |")
    lines += ["", "![phases](phases.png)", ""]
    return lines


def _gan_lines(folder: Path) -> list[str]:
    """The report's GAN scores section (the paper's Table 2; none without gan_scores.json)."""
    gan_path = folder / "gan_scores.json"
    if not gan_path.is_file():
        return []
    gan = json.loads(gan_path.read_text())
    lines = ["## GAN scores (the paper's Table 2, with our backbones)", "",
             f"**{gan.get('note', 'not comparable with the paper')}.**", "",
             "| | Inception-style score | Frechet distance | steps | pictures |",
             "| --- | --- | --- | --- | --- |"]
    for name, row in gan.items():
        if isinstance(row, dict):
            lines.append(f"| {name} | {row['inception_style_score']:.2f} +- "
                         f"{row['spread']:.2f} | {row['frechet_distance']:.0f} | "
                         f"{row.get('steps') or '-'} | {row['images']} |")
    lines += ["", "The real row is the held-out renders themselves (their distance: to "
              "as many training renders, the bias floor of so few samples).", ""]
    return lines


def _failure_lines(rows: list[dict[str, Any]]) -> list[str]:
    """The report's list of the runs that did not succeed."""
    lines = ["## Runs that did not succeed", ""]
    failures = [r for r in rows if not success(r)]
    if not failures:
        lines.append("None.")
        return lines
    lines += ["| suite | scenario | seed | detector | outcome | stopped at | reason | "
              "run folder (camera.gif) |", "| --- |" + " --- |" * 7]
    for r in failures:
        lines.append(f"| {r['suite']} | {r['scenario']} | {r['seed']} | {r['detector']} | "
                     f"{r['outcome']} ({r['status']}) | {r['chosen_variant'] or '-'} | "
                     f"{r['reason']} | {r['run_dir']} |")
    return lines
