"""docs/results.md, generated from the committed reports (`hlp results`), so the numbers a
reader sees first are the reports' own and cannot drift from them.

Reads: data/ingested/report.json, data/segmented/report.json, reports/table1.json,
reports/baselines.json, reports/generalisation.json, reports/scene_heldout.json,
reports/learning_curve.json, reports/calibration_corrected.json, reports/robot.json and
reports/full/robot.json. A report that is absent is said to be absent.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pipeline.atomic import atomic_file
from pipeline.plan.heldout import CEILING, METHODS

SOURCES = {
    "ingest": "data/ingested/report.json",
    "segment": "data/segmented/report.json",
    "table1": "reports/table1.json",
    "baselines": "reports/baselines.json",
    "generalisation": "reports/generalisation.json",
    "heldout": "reports/scene_heldout.json",
    "curve": "reports/learning_curve.json",
    "calibration": "reports/calibration_corrected.json",
    "robot_full": "reports/full/robot.json",
}
TABLE1 = ("cg_accuracy", "co_accuracy", "s_hlp", "i_d", "i_e")


def _load(root: Path) -> dict[str, dict | None]:
    out = {}
    for name, rel in SOURCES.items():
        path = root / rel
        out[name] = json.loads(path.read_text()) if path.is_file() else None
    return out


def _n(x, spec: str = ".3f") -> str:
    """A number as `spec` says, or '–' where a report has none (a sample too small for it)."""
    if x is None or (isinstance(x, float) and x != x):
        return "–"
    return format(x, spec)


def _ms(x: dict) -> str:
    return f"{_n(x['mean'])} ± {_n(x['std'])}"


def _ingest(r: dict, s: dict) -> list[str]:
    lines = [
        "## The data",
        "",
        f"- Ingest: {r['trials_found']:,} trials found, {r['trials_ok']:,} ok, "
        f"{r['trials_quarantined']:,} quarantined; {r['structured_success_ok']:,} structured "
        f"successes (`data/ingested/report.json`).",
    ]
    for mode, m in (s or {}).get("modes", {}).items():
        lines.append(
            f"- Segment, {mode}: {m['segmented']:,} segmented, {m['rejected']:,} rejected."
        )
    return [*lines, ""]


def _table1(t: dict) -> list[str]:
    lines = [
        "## Table I (participants the models never saw; mean ± std over 5 folds)",
        "",
        "| mode | " + " | ".join(TABLE1) + " | learned selection s_HLP |",
        "|---|" + "---|" * (len(TABLE1) + 1),
        "| paper | " + " | ".join(_ms(t["paper"][k]) for k in TABLE1) + " | – |",
    ]
    for mode, m in t["modes"].items():
        learned = m.get("learned_selection", {}).get("s_hlp")
        lines.append(
            f"| {mode} | " + " | ".join(_ms(m["table1"][k]) for k in TABLE1)
            + f" | {_ms(learned) if learned else '–'} |"
        )  # fmt: skip
    return [*lines, "", "Details: reports/table1.md.", ""]


def _baselines(b: dict) -> list[str]:
    lines = [
        "## Every block beside its trivial rule (s_HLP, mean over test trials)",
        "",
        "| mode | block | learned selection | paper rule | line rule | random |",
        "|---|---|---|---|---|---|",
    ]
    cells: dict[tuple, dict] = {}
    for r in b["rows"]:
        cells.setdefault((r["mode"], r["block"]), {})[r["method"]] = r["s_hlp"]
    for (mode, block), m in cells.items():
        row = ["–" if v is None else f"{v:.3f}" for v in
               (m.get(k) for k in ("hlp_learned", "hlp", "line", "random"))]  # fmt: skip
        lines.append(f"| {mode} | {block} | " + " | ".join(row) + " |")
    return [*lines, "", "Details and the exact moved-set agreement: reports/baselines.md.", ""]


def _heldout(h: dict) -> list[str]:
    lines = [
        "## Scenes nobody in training did",
        "",
        f"{h['trials']} test trials on {h['scenes']} shared scenes, each new to the person and "
        "to every model that planned it (reports/scene_heldout.md):",
        "",
    ]
    entries = [(METHODS.get(k, k), v) for k, v in h["methods"].items()]
    entries += [(f"ceiling: {CEILING.get(k, k)}", v) for k, v in h["ceiling"].items()]
    for k, v in entries:
        ci = v.get("ci") or [None, None]
        lines.append(f"- {k}: {_n(v.get('s_hlp'))} [{_n(ci[0])}, {_n(ci[1])}]")
    if h.get("gap_closed") is not None:
        ci = h.get("gap_closed_ci") or [None, None]
        gap = f"{_n(h['gap_closed'], '.2f')} [{_n(ci[0], '.2f')}, {_n(ci[1], '.2f')}]"
        lines.append(f"- the gap closed (learned - line) / (majority - line): {gap}")
    return [*lines, ""]


def _curve(c: dict, k: dict | None) -> list[str]:
    lines = ["## More people, and one person's own demos", ""]
    for p in c["points"]:
        lines.append(
            f"- {p['selection']} selection, {p['size']} training participants: s_HLP "
            f"{_n(p['mean'])} ({p['count']} draws)"
        )
    if k:
        pairs = zip(k["ks"], k["s_hlp_mean"], strict=True)
        text = ", ".join(f"k = {n}: {_n(m)}" for n, m in pairs)
        lines.append(f"- calibration to a new person from k of their demos: {text}")
    return [
        *lines,
        "",
        "Details: reports/learning_curve.json, reports/calibration_corrected.md.",
        "",
    ]


def _robot(r: dict) -> list[str]:
    lines = [
        "## The robot (the full sweep, reports/full/robot.md)",
        "",
        f"{r['params']['scenes']} scenes x {r['params']['seeds']} optimiser seeds a condition; "
        "clean success (the headline) per method:",
        "",
        "| condition | " + " | ".join(m.upper() for m in next(iter(r["table"].values())))
        + " | HLP against STO | HLP against CORRIDOR |",
    ]  # fmt: skip
    width = len(next(iter(r["table"].values())))
    lines.append("|---|" + "---|" * (width + 2))
    for c, methods in r["table"].items():
        pairs = r["comparison"].get(c, {})
        verdicts = []
        for b in ("sto", "corridor"):
            p = pairs.get(b, {})
            v = p.get("verdict") or "not decided"
            verdicts.append(f"{100 * p['difference']:+.0f} points, {v}" if p else "–")
        lines.append(
            f"| {c} | " + " | ".join(_n(m['clean_success_rate'], '.0%') for m in methods.values())
            + " | " + " | ".join(verdicts) + " |"
        )  # fmt: skip
    return [*lines, ""]


def markdown(root: str | Path) -> str:
    """docs/results.md from the reports under `root` (the repository)."""
    r = _load(Path(root))
    lines = [
        "# Results",
        "",
        "Generated by `hlp results` from the committed reports (`dvc repro` makes them); every "
        "number here is a report's, and each section names the report with the details.",
        "",
    ]
    if r["ingest"]:
        lines += _ingest(r["ingest"], r["segment"])
    if r["table1"]:
        lines += _table1(r["table1"])
    if r["baselines"]:
        lines += _baselines(r["baselines"])
    if r["heldout"]:
        lines += _heldout(r["heldout"])
    if r["curve"]:
        lines += _curve(r["curve"], r["calibration"])
    if r["robot_full"]:
        lines += _robot(r["robot_full"])
    missing = [SOURCES[k] for k, v in r.items() if v is None]
    if missing:
        lines += [f"Not generated yet: {', '.join(missing)}.", ""]
    return "\n".join(lines)


def write(root: str | Path, out: str | Path) -> Path:
    with atomic_file(Path(out)) as tmp:
        tmp.write_text(markdown(root))
    return Path(out)


def main(args) -> int:
    """`hlp` results: its options are declared in `pipeline/stages.py`."""
    path = write(args.root, args.out)
    print(f"results: {path} written from the reports under {args.root}", file=sys.stderr)
    return 0
