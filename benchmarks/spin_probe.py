#!/usr/bin/python3
"""Does the intruder's spin tell a rolling resistance from a stronger grain friction?

    spin_probe.py --cache runs/diagnose-cache/calibration-<key> [--packings 0,1,2] [--radius R]

Both make the
bed stronger, and neither the tension nor the tether/intruder positions tell them apart. The
physics says they act on the intruder's rotation in opposite directions: a rolling resistance
is a torque against the relative rotation at every contact, so it slows the intruder's spin;
a higher sliding friction passes more tangential force, and more torque, to it.

This reads the drags that the diagnosis cache holds for the cases below (``drag.in`` writes
the intruder's angular velocity about the axis normal to the drag plane, ``intruder_wy_rad_s``,
stock `compute property/atom omegay`) and prints per case, over the part of the drag where the
intruder has moved 2 cm and is still buried (the window's depth > 2 cm): the mean of
|omega_y| R (a speed, m/s, to compare with the drag rate) and the mean tension. Nothing is
run: a case is shown on the packings its cache folder holds (a diagnosis or a prepared set-up
that needed it ran it).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

# case name -> the cache's drag folder: fingerprints of a stronger grain friction and of both rolling laws
CASES = {
    "baseline": "baseline",
    "grain friction 0.59": "phi_gg=30.4555",
    "rolling cdt 0.2": "mu_roll=0.2",
    "rolling epsd2 0.2": "mu_roll=0.2_prepare=mu_roll,roll_model_roll_model=epsd2",
}


def spin_statistics(series: Path, radius: float) -> dict:
    s = pd.read_csv(series)
    part = s[((s.intruder_x_m - s.intruder_x_m.iloc[0]) > 0.02) & (s.depth_m > 0.02)]
    return {
        "spin_speed_m_s": float(np.mean(np.abs(part.intruder_wy_rad_s))) * radius,
        "mean_T_N": float(part.tension_N.mean()),
        "buried_samples": len(part),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--cache", type=Path, required=True, help="a diagnosis cache folder (calibration-<key>)"
    )
    p.add_argument(
        "--packings",
        default="0,1,2,8,9,10,11,12",
        help="comma-separated packings; a case is shown on those its cache folder holds",
    )
    p.add_argument(
        "--radius",
        type=float,
        default=0.0125,
        help="intruder radius [m] (the calibration box's 25 mm intruder)",
    )
    a = p.parse_args(argv)
    cache = a.cache.resolve()
    radius = a.radius
    rows = []
    for case, folder in CASES.items():
        for pk in (int(x) for x in a.packings.split(",")):
            series = cache / "drags" / folder / f"p{pk:03d}" / "series.csv"
            if not (series.parent / "drag.txt").exists():
                continue
            if "intruder_wy_rad_s" not in pd.read_csv(series, nrows=0).columns:
                sys.exit(
                    f"spin_probe: {series} has no intruder_wy_rad_s: a cache of decks older "
                    "than the column"
                )
            rows.append({"case": case, "packing": pk, **spin_statistics(series, radius)})
            print(
                f"spin_probe: {case} p{pk:03d}: |omega| R {rows[-1]['spin_speed_m_s']:.3f} m/s, "
                f"T {rows[-1]['mean_T_N']:.1f} N",
                flush=True,
            )
    if not rows:
        sys.exit(f"spin_probe: {cache} holds none of the cases' drags")
    df = pd.DataFrame(rows)
    print(
        df.groupby("case")[["spin_speed_m_s", "mean_T_N"]]
        .agg(["mean", "std", "count"])
        .round(3)
        .to_string()
    )
    base = df[df.case == "baseline"].set_index("packing")
    for case in df.case.unique():
        if case == "baseline":
            continue
        c = df[df.case == case].set_index("packing")
        common = c.index.intersection(base.index)
        if len(common):
            d = c.loc[common, "spin_speed_m_s"] - base.loc[common, "spin_speed_m_s"]
            print(
                f"{case}: paired change of |omega| R on {len(common)} packings: "
                f"{d.mean():+.3f} +- {d.std(ddof=1) if len(d) > 1 else float('nan'):.3f} m/s"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
