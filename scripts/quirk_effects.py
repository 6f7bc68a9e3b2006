"""How much each correction changes the segment stage's counts (for docs/decisions.md).

Runs the reference mode with one quirk fixed at a time, then the full corrected mode, over
an ingest output, and prints a markdown table of the counts that move.

    python scripts/quirk_effects.py [--in data/ingested]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import multiprocessing
from pathlib import Path

import pyarrow as pa

from pipeline import schemas
from pipeline.core.modes import MODES, Quirks
from pipeline.demos import demo_trials, participant_demos
from pipeline.segment.run import mode_report
from pipeline.segment.tables import add_demo, new_tables


def _one(ingest: str, participant: str, rows: list[dict], q: Quirks):
    demos = participant_demos(Path(ingest), participant, rows, q.mirror_left_handed)
    tables = new_tables()
    for demo in demos:
        add_demo(tables, demo, q)
    return {name: cols.table() for name, cols in tables.items()}


def counts(ingest: Path, q: Quirks, pool) -> dict:
    by_p: dict[str, list[dict]] = {}
    for row in demo_trials(ingest).to_pylist():
        by_p.setdefault(row["participant"], []).append(row)
    parts = list(
        pool.map(
            _one,
            *zip(*[(str(ingest), p, rows, q) for p, rows in sorted(by_p.items())], strict=True),
        )
    )
    tables = {
        n: schemas.conform(pa.concat_tables([p[n] for p in parts]), s, n)
        for n, s in schemas.SEGMENT_TABLES.items()
    }
    r = mode_report(tables)
    e = r["examples"]
    return {
        "segmented": r["segmented"],
        "[1 1]/[1 0]/[0 0]/[0 1]": "/".join(
            str(r["interaction"].get(k, 0)) for k in ("[1 1]", "[1 0]", "[0 0]", "[0 1]")
        ),
        "Cg rows (pos)": f"{e['examples_gap']['rows']} ({e['examples_gap']['positive']})",
        "Co rows (pos)": f"{e['examples_object']['rows']} ({e['examples_object']['positive']})",
        "Cd FF labels": e["examples_direction"]["labels"].get("FF", 0),
        "Cd LL / RR": "{} / {}".format(
            *(e["examples_direction"]["labels"].get(k, 0) for k in ("LL", "RR"))
        ),
        "Ra dir FL / FR": "{} / {}".format(
            *(e["examples_arm"]["dir"].get(k, 0) for k in ("FL", "FR"))
        ),
        "Ra rows": e["examples_arm"]["rows"],
        "Cc mean collision": round(
            float(pa.compute.mean(tables["examples_path"]["collision"]).as_py()), 5
        ),
        "Ra mean abs dist_z": round(
            float(pa.compute.mean(pa.compute.abs(tables["examples_arm"]["dist_z"])).as_py()), 4
        ),
        "[1 0] labels on (object, gap)": sum(
            1
            for d in tables["demos"].to_pylist()
            if d["interaction"] == "[1 0]" and d["path_i"] >= 5
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--in", dest="inp", type=Path, default=Path("data/ingested"))
    args = ap.parse_args()
    ref = MODES["reference"]
    variants = {"reference": ref}
    for f in dataclasses.fields(Quirks):
        variants[f"+ {f.name}"] = dataclasses.replace(ref, **{f.name: True})
    variants["corrected"] = MODES["corrected"]
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        results = {name: counts(args.inp, q, pool) for name, q in variants.items()}
    keys = list(results["reference"])
    print("| variant | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, r in results.items():
        print(f"| {name} | " + " | ".join(str(r[k]) for k in keys) + " |")


if __name__ == "__main__":
    main()
