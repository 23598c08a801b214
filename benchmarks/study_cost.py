#!/usr/bin/env python3
"""Measured cost of a study: wall time of every run, totals, and the paper programme.

    .venv/bin/python benchmarks/study_cost.py STUDY_DIR

Reads every run's meta.json (wall_time_s, ranks, status) and prints, from those
measurements only:

- the wall time and core-seconds (wall x ranks) of each drag, as a K x V table,
  and of the settle;
- the study's total wall time and core-hours;
- the paper programme (8 rates x 4 stiffnesses x 20 packings + 20 settles) in
  core-hours, as 20 times this study's per-packing cost (the drags of one packing
  and its settle), valid when the study holds one packing of the paper's domain;
- the saving from reusing packings: without reuse every drag would need its own
  settle, so the saving is (drags - packings) x the measured settle cost.

Runs made while other work shared the machine are slower than on a quiet one;
the note under the table says how many cores the study's runs had.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from intruder.tables import markdown


def collect(study: Path) -> pd.DataFrame:
    rows = []
    for meta_path in sorted(study.glob("*/p*/meta.json")):
        m = json.loads(meta_path.read_text())
        v = m.get("variables", {})
        stage = m.get("stage")
        rows.append(
            {
                "run": str(meta_path.parent.relative_to(study)),
                "stage": stage,
                "status": m.get("status"),
                "K": float(v["K"]) if stage == "drag" else None,
                "V": float(v["V"]) if stage == "drag" else None,
                "ranks": m.get("ranks", 1),
                "wall_s": m.get("wall_time_s"),
                "sim_s": float(m.get("summary", {}).get("drag_time_s", "nan"))
                if stage == "drag"
                else float(m.get("summary", {}).get("settle_time_s", "nan")),
            }
        )
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", type=Path)
    a = p.parse_args(argv)
    df = collect(a.study)
    if df.empty:
        print(f"{a.study}: no runs", file=sys.stderr)
        return 1
    ok = df[df["status"] == "ok"].copy()
    ok["core_s"] = ok["wall_s"] * ok["ranks"]
    drags = ok[ok["stage"] == "drag"]
    settles = ok[ok["stage"] == "settle"]
    print(f"# {a.study}: {len(ok)} finished runs ({len(df) - len(ok)} not finished)\n")
    if not drags.empty:
        wall = drags.pivot_table(index="K", columns="V", values="wall_s")
        wall.columns = [f"{v:g}" for v in wall.columns]
        wall["sum"] = wall.sum(axis=1)
        print("wall time per drag [s] (rows K [N/m], columns V [m/s]):\n")
        print(markdown(wall, index="K \\ V", floatfmt=".0f"))
        sim = drags.pivot_table(index="K", columns="V", values="sim_s")
        sim.columns = [f"{v:g}" for v in sim.columns]
        print("simulated drag time [s]:\n")
        print(markdown(sim, index="K \\ V", floatfmt=".3g"))
    ranks = sorted(set(ok["ranks"]))
    total_core_h = ok["core_s"].sum() / 3600
    print(f"\nsettle: {settles['wall_s'].sum():.0f} s wall on {list(settles['ranks'])} rank(s)")
    print(f"drags: {len(drags)}, {drags['wall_s'].sum():.0f} s wall; ranks per run {ranks}")
    print(f"study total: {ok['wall_s'].sum() / 3600:.2f} h wall, {total_core_h:.2f} core-h")
    n_pack = max(len(settles), 1)
    if len(settles) and len(drags):
        per_packing = ok["core_s"].sum() / n_pack
        print(
            f"per packing (settle + {len(drags) // n_pack} drags): {per_packing / 3600:.2f} core-h"
        )
        print(
            f"paper programme (20 packings x 32 drags + 20 settles): "
            f"{20 * per_packing / 3600:.1f} core-h  (20 x this study's per-packing cost)"
        )
        settle_core_s = settles["core_s"].mean()
        saved = (len(drags) - len(settles)) * settle_core_s
        print(
            f"saving from reusing packings: {len(drags) - len(settles)} settles of "
            f"{settle_core_s / 3600:.3f} core-h = {saved / 3600:.2f} core-h in this study "
            f"({saved / (saved + ok['core_s'].sum()):.0%} of what it would cost without reuse); "
            f"paper programme: {620 * settle_core_s / 3600:.0f} core-h"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
