#!/usr/bin/env python3
"""Full-scale parametric domain: settle cost, MPI speedup, drag cost per rate.

What it does (all through intruder.stage.run_stage(), the decks of inputs/):
  1. Settles packing 0 of the parametric domain with every default
     (inputs/settle.in -var setup parametric: 20 x 20 diameters, cover
     0.51 m, ~27 500 grains; seeds 10007 / 10009) into
     benchmarks/out/parametric_p0/, or reuses it. Prints the grain count,
     the settle wall time and, from settle.txt, the solid fraction in the
     window, the intruder's depth and the vertical stress at the intruder
     (paper: 8 kPa; the issue's bound 8 +- 1 kPa).
  2. Speedup: the same drag (K = 1000 N/m, V = 4 m/s, the whole drag to
     x_stop = 18 diameters, ~0.04 s of simulated time) on 1 and 2 MPI
     ranks, interleaved (1 2, 2 1, 1 2, ...), --repeats each. Speedup =
     median wall(1) / median wall(2), also from the summed LIGGGHTS loop
     times; the processor grid is read from each log.
  3. Drag cost per rate (K = 1000 N/m, 2 ranks, one full drag to x_stop):
     rates from the fastest down. Before each rate the wall time is
     predicted from the slowest full drag so far (wall per simulated second,
     times the nominal drag time (x_stop - x0)/V stretched by the lag
     factor that drag showed); a rate whose predicted time would take the
     total past --budget minutes is not run fully but measured over
     --probe s of drag (t_max = probe: the deck then stops with its
     "did not reach x_stop" error, expected here) and extrapolated: wall =
     startup + (wall per simulated second of the probe) x (extrapolated
     drag time), with the drag time = nominal x lag factor of the slowest
     full run. Such rows are marked 'extrapolated'.
  4. Cost table in core-hours (wall x ranks) and the total of the paper's
     programme: 8 rates x 4 stiffnesses x 20 packings = 640 drags + 20
     settles, with K = 1000 standing in for every stiffness.
  5. With --drag-times STUDY_DIR (a study of the parametric domain, e.g. the
     laptop profile's folder): the programme again, each (K, V) case costed
     from its own simulated drag time in that study (soft springs lag, so
     K = 100 drags run longer than K = 1000 ones): wall(K, V) = startup(V) +
     (wall per simulated second)(V) x drag time(K, V), both factors of V
     measured in step 3 on this machine. The drag times are physics, not
     machine speed, so a study run on a busy machine serves.
     --reuse-json skips steps 2-3 and takes them from the last run's
     bench_parametric.json.

Example:
  .venv/bin/python benchmarks/bench_parametric.py   # --exe DRIVER for another build
"""

import argparse
import json
import statistics
import sys
from pathlib import Path

import _harness as h
from intruder.files import read_summary
from intruder.tables import markdown

RATES = (0.25, 0.5, 1, 2, 4, 8, 16, 32)
K = 1000
DELTA = 0.010
X0, XSTOP = 2 * DELTA, 18 * DELTA
PROGRAMME = {"rates": 8, "stiffnesses": 4, "packings": 20}


def settle(args):
    out = Path(args.outdir) / "parametric_p0"
    variables = {"setup": "parametric", "seed": 10007, "seed_sizes": 10009}
    meta = h.settled(
        out,
        variables,
        "the parametric domain",
        args.settle_ranks,
        args.exe,
        args.max_wait,
        args.inputs,
        resettle=args.resettle,
    )
    if not meta["reused"]:
        (out / "bench_meta.json").write_text(
            json.dumps(
                {k: meta[k] for k in ("others", "own_cpu_s", "loop_sum_s", "steps", "grid")},
                indent=1,
            )
        )
    return out, meta


def drag_vars(packing_dir, V, extra=None):
    v = {"setup": "parametric", "packing": str(packing_dir / "packing.restart"), "K": K, "V": V}
    v.update(extra or {})
    return v


def study_drag_times(study: Path) -> dict:
    """{(K, V): [simulated drag time of each packing]} from a study's drag.txt files."""
    times = {}
    for txt in sorted(Path(study).glob("k*_v*/p*/drag.txt")):
        d = read_summary(txt)
        key = (float(d["K_N_per_m"]), float(d["V_m_per_s"]))
        times.setdefault(key, []).append(float(d["drag_time_s"]))
    if not times:
        sys.exit(f"--drag-times: no k*_v*/p*/drag.txt under {study}")
    return times


def programme_by_case(rows, study: Path, smeta: dict) -> float:
    """Step 5: every (K, V) case costed from its own drag time (see the docstring)."""
    times = study_drag_times(study)
    by_v = {r["V"]: r for r in rows if r["kind"] != "failed"}
    ks = sorted({k for k, _ in times})
    vs = sorted(by_v)
    print()
    print(
        f"drag cost per case [s wall, 2 ranks] from the drag times in {study} "
        f"(median over its packings) and this machine's per-rate cost (K = {K} runs)"
    )
    total_drag_s = 0.0
    missing = []
    table = []
    for k in ks:
        row, row_sum = {"K \\ V": f"{k:g}"}, 0.0
        for v in vs:
            if (k, v) not in times:
                missing.append((k, v))
                row[f"{v:g}"] = "-"
                continue
            r = by_v[v]
            startup = r["wall"] - r["per_sim_s"] * r["drag_time"]
            w = startup + r["per_sim_s"] * statistics.median(times[(k, v)])
            row[f"{v:g}"] = f"{w:.0f}"
            row_sum += w
        total_drag_s += row_sum
        table.append({**row, "sum": f"{row_sum:.0f}"})
    print(markdown(table))
    if missing:
        print(f"cases missing from the study: {missing}")
    settle_ch = smeta["wall_time_s"] * smeta["ranks"] / 3600
    per_packing = 2 * total_drag_s / 3600
    n = PROGRAMME["packings"]
    total = n * (settle_ch + per_packing)
    print(
        f"  one packing: {len(ks) * len(vs) - len(missing)} drags {per_packing:.3f} core-h "
        f"+ settle {settle_ch:.4f} core-h"
    )
    print(
        f"  programme ({n} packings): {total:.2f} core-h = {total / 2:.2f} h wall on this "
        f"2-core machine"
    )
    return total


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    h.add_common_arguments(p, max_wait=10.0, inputs=True)
    p.add_argument("--settle-ranks", type=int, default=2)
    p.add_argument("--resettle", action="store_true")
    p.add_argument("--repeats", type=int, default=3, help="speedup repeats per rank count")
    p.add_argument("--speedup-rate", type=float, default=4.0)
    p.add_argument("--rates", default=",".join(str(r) for r in RATES))
    p.add_argument(
        "--budget",
        type=float,
        default=40.0,
        help="minutes of wall time for the full drags of step 3 (default 40)",
    )
    p.add_argument(
        "--probe",
        type=float,
        default=0.05,
        help="simulated drag time of an extrapolated rate (s, default 0.05)",
    )
    p.add_argument("--skip-speedup", action="store_true")
    p.add_argument(
        "--drag-times",
        type=Path,
        default=None,
        metavar="STUDY_DIR",
        help="cost every (K, V) case from its simulated drag time in this study",
    )
    p.add_argument(
        "--reuse-json",
        action="store_true",
        help="take the speedup and per-rate rows from OUTDIR/bench_parametric.json",
    )
    args = p.parse_args()
    rates = sorted((float(r) for r in args.rates.split(",")), reverse=True)
    h.resolve(args, "parametric domain: settle, speedup, drag cost")

    # -- 1. settle ------------------------------------------------------------
    pdir, smeta = settle(args)
    s = smeta["summary"]
    extra = {}
    bm = pdir / "bench_meta.json"
    if bm.exists():
        extra = json.loads(bm.read_text())
    print()
    print(
        "settled packing 0 (seed 10007, seed_sizes 10009), "
        + ("reused" if smeta["reused"] else "settled now")
        + f": {pdir}"
    )
    print(f"  grains                        {smeta.get('grain_count')}")
    print(
        f"  settle wall time              {smeta['wall_time_s']:.1f} s on "
        f"{smeta['ranks']} rank(s) ({smeta['wall_time_s'] * smeta['ranks'] / 3600:.4f} "
        f"core-h); loop time {extra.get('loop_sum_s', float('nan')):.1f} s over "
        f"{extra.get('steps', 0)} steps; grid {extra.get('grid', '?')}; "
        f"others {extra.get('others', float('nan')):.2f} cores"
    )
    print(
        f"  simulated settle time         {s.get('settle_time_s')} s "
        f"(dt {s.get('timestep_s'):.4g} s)"
    )
    print(f"  solid fraction (window)       {s.get('solid_fraction_window'):.4f}")
    print(f"  free surface                  {s.get('free_surface_m'):.4f} m")
    print(
        f"  intruder z, depth             {s.get('intruder_z_m'):.4f} m, "
        f"{s.get('intruder_depth_m'):.4f} m"
    )
    sig = s.get("vertical_stress_at_intruder_Pa")
    ok = abs(sig - 8000.0) <= 1000.0
    print(
        f"  vertical stress at intruder   {sig:.0f} Pa (paper 8 kPa; bound 8 +- 1 kPa: "
        f"{'MET' if ok else 'NOT MET'})",
        flush=True,
    )

    saved = Path(args.outdir) / "bench_parametric.json"
    if args.reuse_json:
        old = json.loads(saved.read_text())
        print(f"\n# speedup and per-rate drags from {saved}")
        rows = old["drags"]
        for r in rows:
            print(
                f"#   V = {r['V']:g}: {r['drag_time']:.4f} s drag in {r['wall']:.1f} s wall "
                f"({r['kind']})"
            )
        if args.drag_times:
            programme_by_case(rows, args.drag_times, smeta)
        return 0

    # -- 2. speedup -------------------------------------------------------------
    sp = {1: [], 2: []}
    if not args.skip_speedup:
        print()
        print(
            f"# speedup: K = {K}, V = {args.speedup_rate} m/s, full drag, "
            f"{args.repeats} repeats per rank count, interleaved",
            flush=True,
        )
        for r in range(args.repeats):
            for ranks in (1, 2) if r % 2 == 0 else (2, 1):
                out = pdir / f"speedup_np{ranks}_r{r}"
                m = h.timed_stage(
                    "drag",
                    out,
                    drag_vars(pdir, args.speedup_rate),
                    ranks,
                    args.exe,
                    args.max_wait,
                    args.inputs,
                )
                if m["status"] != "ok":
                    sys.exit(f"speedup run {out} failed: {m.get('error')}")
                m["drag_time_s"] = read_summary(out / "drag.txt").get("drag_time_s")
                sp[ranks].append(m)
                print(
                    f"#   repeat {r + 1} np {ranks}: wall {m['wall_time_s']:.2f} s, loop "
                    f"{m['loop_sum_s']:.2f} s, {m['steps']} steps, grid {m['grid']}, "
                    f"others {m['others']:.2f}",
                    flush=True,
                )
        w1 = statistics.median(m["wall_time_s"] for m in sp[1])
        w2 = statistics.median(m["wall_time_s"] for m in sp[2])
        l1 = statistics.median(m["loop_sum_s"] for m in sp[1])
        l2 = statistics.median(m["loop_sum_s"] for m in sp[2])
        paired = statistics.median(
            a["wall_time_s"] / b["wall_time_s"] for a, b in zip(sp[1], sp[2])
        )
        print()
        print(
            f"speedup (K = {K} N/m, V = {args.speedup_rate} m/s, drag time "
            f"{sp[2][0]['drag_time_s']} s simulated, {sp[2][0]['steps']} steps)"
        )
        hdr = (
            f"{'ranks':>5s} {'wall med':>9s} {'min':>7s} {'max':>7s} "
            f"{'loop med':>9s} {'grid':>12s} {'others':>7s}"
        )
        print(hdr)
        print("-" * len(hdr))
        for ranks in (1, 2):
            ws = [m["wall_time_s"] for m in sp[ranks]]
            print(
                f"{ranks:5d} {statistics.median(ws):9.2f} {min(ws):7.2f} {max(ws):7.2f} "
                f"{statistics.median(m['loop_sum_s'] for m in sp[ranks]):9.2f} "
                f"{sp[ranks][0]['grid']:>12s} "
                f"{statistics.median(m['others'] for m in sp[ranks]):7.2f}"
            )
        grid_ok = all(m["grid"] in ("2 by 1 by 1", "1 by 2 by 1") for m in sp[2])
        print(
            f"speedup = {w1 / w2:.3f} (wall, medians), {paired:.3f} (paired), "
            f"{l1 / l2:.3f} (loop times); target >= 1.6: "
            f"{'MET' if w1 / w2 >= 1.6 else 'NOT MET'}; 2-rank grid "
            f"{'2 by 1 by 1 or 1 by 2 by 1: OK' if grid_ok else 'NOT as expected'}",
            flush=True,
        )

    # -- 3. drag cost per rate ----------------------------------------------------
    print()
    print(
        f"# full drags, K = {K} N/m, 2 ranks, fastest first; budget {args.budget} min", flush=True
    )
    rows = []
    spent = 0.0
    ref = None  # the slowest full drag so far: (wall/sim-s, startup, lag factor)
    for V in rates:
        nominal = (XSTOP - X0) / V
        reuse = None
        if abs(V - args.speedup_rate) < 1e-12 and sp[2]:
            reuse = sorted(sp[2], key=lambda m: m["wall_time_s"])[len(sp[2]) // 2]
        predicted = None
        if ref is not None:
            predicted = ref["startup"] + ref["per_sim_s"] * nominal * ref["lag"]
        if reuse is None and predicted is not None and spent + predicted > 60 * args.budget:
            out = pdir / f"probe_k{K}_v{V:g}"
            m = h.timed_stage(
                "drag",
                out,
                drag_vars(pdir, V, {"t_max": args.probe, "chunk_dt": 0.01}),
                2,
                args.exe,
                args.max_wait,
                args.inputs,
            )
            if m["status"] != "ok" and "did not reach x_stop" not in str(m.get("error")):
                sys.exit(f"probe {out} failed: {m.get('error')}")
            sim = m["steps"] * float(s.get("timestep_s"))
            per = m["loop_sum_s"] / sim
            if m["status"] == "ok":
                # the probe reached x_stop: it is a full drag
                t_drag = float(read_summary(out / "drag.txt").get("drag_time_s"))
                rows.append(
                    {
                        "V": V,
                        "wall": m["wall_time_s"],
                        "drag_time": t_drag,
                        "kind": "full (probe reached x_stop)",
                        "per_sim_s": per,
                        "others": m["others"],
                        "nominal": nominal,
                    }
                )
                spent += m["wall_time_s"]
                print(
                    f"#   V = {V:g}: the probe reached x_stop: {t_drag:.4f} s drag in "
                    f"{m['wall_time_s']:.1f} s wall",
                    flush=True,
                )
                continue
            startup = m["wall_time_s"] - m["loop_sum_s"]
            t_drag = nominal * ref["lag"]
            wall = startup + per * t_drag
            rows.append(
                {
                    "V": V,
                    "wall": wall,
                    "drag_time": t_drag,
                    "kind": "extrapolated",
                    "probe_wall": m["wall_time_s"],
                    "probe_sim": sim,
                    "per_sim_s": per,
                    "others": m["others"],
                    "nominal": nominal,
                }
            )
            spent += m["wall_time_s"]
            print(
                f"#   V = {V:g}: probe {sim:.4f} s simulated in {m['wall_time_s']:.1f} s "
                f"wall ({per:.0f} s wall per simulated s); extrapolated to "
                f"{t_drag:.3f} s drag: {wall:.0f} s",
                flush=True,
            )
            continue
        if reuse is not None:
            m = reuse
            kind = "full (speedup run)"
        else:
            out = pdir / f"drag_k{K}_v{V:g}"
            m = h.timed_stage(
                "drag", out, drag_vars(pdir, V), 2, args.exe, args.max_wait, args.inputs
            )
            if m["status"] != "ok":
                print(f"#   V = {V:g}: FAILED: {m.get('error')}", flush=True)
                rows.append(
                    {
                        "V": V,
                        "wall": float("nan"),
                        "drag_time": float("nan"),
                        "kind": "failed",
                        "others": m["others"],
                        "nominal": nominal,
                    }
                )
                spent += m["wall_time_s"]
                continue
            m["drag_time_s"] = read_summary(out / "drag.txt").get("drag_time_s")
            kind = "full"
            spent += m["wall_time_s"]
        t_drag = float(m["drag_time_s"])
        per = m["loop_sum_s"] / t_drag
        ref = {
            "per_sim_s": per,
            "startup": m["wall_time_s"] - m["loop_sum_s"],
            "lag": t_drag / nominal,
        }
        rows.append(
            {
                "V": V,
                "wall": m["wall_time_s"],
                "drag_time": t_drag,
                "kind": kind,
                "per_sim_s": per,
                "others": m["others"],
                "nominal": nominal,
                "predicted": predicted,
            }
        )
        pred = f", predicted {predicted:.0f} s" if predicted is not None else ""
        print(
            f"#   V = {V:g}: {t_drag:.4f} s drag (nominal {nominal:.4f} s) in "
            f"{m['wall_time_s']:.1f} s wall{pred}, others {m['others']:.2f}",
            flush=True,
        )

    rows.sort(key=lambda r: r["V"])
    print()
    print(f"drag cost per rate (K = {K} N/m, packing 0, 2 ranks; core-h = wall x 2 / 3600)")
    hdr = (
        f"{'V (m/s)':>7s} {'nominal (s)':>11s} {'drag (s)':>9s} {'wall (s)':>9s} "
        f"{'wall/sim-s':>10s} {'core-h':>8s} {'others':>6s}  how"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['V']:7g} {r['nominal']:11.4f} {r['drag_time']:9.4f} {r['wall']:9.1f} "
            f"{r.get('per_sim_s', float('nan')):10.0f} {2 * r['wall'] / 3600:8.4f} "
            f"{r['others']:6.2f}  {r['kind']}"
        )
    drag_ch = sum(2 * r["wall"] / 3600 for r in rows)
    settle_ch = smeta["wall_time_s"] * smeta["ranks"] / 3600
    n_set = PROGRAMME["packings"]
    n_drag_sets = PROGRAMME["stiffnesses"] * PROGRAMME["packings"]
    print()
    print("cost of the paper's programme (core-hours = wall x ranks)")
    print(
        f"  settle, per packing            {settle_ch:8.4f} core-h "
        f"({smeta['wall_time_s']:.0f} s on {smeta['ranks']} ranks)"
    )
    print(f"  one drag at each of the {len(rows)} rates {drag_ch:8.4f} core-h (K = {K}, 2 ranks)")
    total = n_set * settle_ch + n_drag_sets * drag_ch
    print(f"  {n_set} settles                      {n_set * settle_ch:8.3f} core-h")
    print(
        f"  {n_drag_sets * len(rows)} drags ({len(rows)} rates x "
        f"{PROGRAMME['stiffnesses']} K x {n_set} packings) {n_drag_sets * drag_ch:8.3f} core-h"
    )
    print(
        f"  total                          {total:8.3f} core-h = "
        f"{total / 2:.2f} h wall on this 2-core machine"
    )
    if args.drag_times:
        programme_by_case(rows, args.drag_times, smeta)
    with open(saved, "w") as f:
        json.dump(
            {
                "settle": {
                    k: smeta.get(k) for k in ("wall_time_s", "ranks", "grain_count", "summary")
                },
                "speedup": {
                    str(k): [
                        {x: m.get(x) for x in ("wall_time_s", "loop_sum_s", "grid", "others")}
                        for m in v
                    ]
                    for k, v in sp.items()
                },
                "drags": rows,
                "total_core_h": total,
            },
            f,
            indent=1,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
