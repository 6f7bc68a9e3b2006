"""The scene-held-out report's names and its section as Table I and the baselines quote it
(the heldout stage writes the report: `pipeline/heldout/report.py`)."""

from __future__ import annotations

METHODS = {
    "hlp_learned": "HLP, learned selection",
    "hlp": "HLP, the paper's rule (least arm collision)",
    "line": "the straight-line rule",
    "random": "a random valid plan",
}
CEILING = {
    "loo_majority": "the others' majority (leave one out)",
    "pairwise": "another person (mean pairwise)",
    "best_plan": "the best single plan of the scene (everyone, in sample)",
}


def table(result: dict) -> list[str]:
    """The methods and the ceiling, each with its interval, as a Markdown table."""
    lines = ["| | s_HLP | 95% interval |", "|---|---|---|"]
    entries = [(text, result["methods"].get(m)) for m, text in METHODS.items()]
    entries += [(f"ceiling: {text}", result["ceiling"].get(c)) for c, text in CEILING.items()]
    for text, r in entries:
        if r is not None:
            lines.append(f"| {text} | {r['s_hlp']:.3f} | {r['ci'][0]:.3f}-{r['ci'][1]:.3f} |")
    return lines


def section(result: dict) -> list[str]:
    """The protocol's headline as a section of another report (Table I, the baselines)."""
    lines = [
        "## Scenes nobody in training did",
        "",
        f"The scene-held-out protocol (reports/scene_heldout.md): {result['protocol']}. Mode "
        f"`{result['mode']}`, {result['trials']} test trials on {result['scenes']} shared "
        "scenes; 95% intervals over scenes.",
        "",
        *table(result),
    ]
    g, ci = result.get("gap_closed"), result.get("gap_closed_ci")
    if g is not None:
        lines += [
            "",
            f"Of the gap between the line rule and the others' majority, the learned selection "
            f"closes {g:.2f} (95% interval {ci[0]:.2f} to {ci[1]:.2f}).",
        ]
    return [*lines, ""]
