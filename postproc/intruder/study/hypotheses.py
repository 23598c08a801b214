"""The reconciliation study (docs/reconciliation.md): the paper's three cases under each
hypothesis that could explain why its forces are 6-24 times the model's.

A hypothesis is a set of deck variables for the settle (the packing) and for the drag.
Packings are shared between hypotheses whose settle variables agree (common random
numbers: the tether and damping hypotheses read the very packings of their baseline)::

    runs/<root>/packings/<packing set>/pNN/          one settle per packing set and packing
    runs/<root>/<hypothesis>/k<K>_v<V>/pNN/          one drag

Every finished run is archived at once, compressed, under ``results/study/<name>/``
(:mod:`intruder.archive`); a run whose archive exists is not run again, and a
packing is settled only while a drag that reads it is still missing. So the study goes
on over several sittings from the committed archives alone.

    .venv/bin/python -m intruder.study.hypotheses run --root runs/reconcile \
        --archive results/study/reconcile --packings 3 [--only d25,d25_dense] [--ranks 1] [--jobs 2]
    .venv/bin/python -m intruder.study.hypotheses status --archive results/study/reconcile
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .. import add_version_option, archive, tables
from ..files import read_json, read_summary
from ..paths import REPO
from ..process import end_children_on_signals
from ..seeds import packing_seeds
from ..stage import run_stage
from .runner import DENSE_BED, Study

# The paper's three cases of Fig. 6 / Section 4.1 (0.25 m/s with 1 and 100 kN/m, and the
# Fig. 5 drag at 8 m/s, 1 kN/m); the fourth, (8 m/s, 100 kN/m), costs little and completes
# the 2 x 2 design.
CASES = [(1000.0, 8.0), (100000.0, 8.0), (1000.0, 0.25), (100000.0, 0.25)]  # cheapest first
# the force chains (Fig. 6c) are not what this study compares: every 4th sample saves CPU
DRAG_DEFAULTS = {"chains_every": 4}
# records each run's CPU time (user + system, all ranks): on a shared machine wall x ranks
# overstates the cost (docs/reconciliation.md)
CPU_WRAPPER = REPO / "scripts" / "cpu-time-wrapper.sh"

# packing sets: the settle variables of each
PACKING_SETS = {
    "d10": {},  # the paper's defaults (delta 10 mm)
    "d25": {"delta": 0.025},  # the calibration's grain size
    # initial solid fraction 0.65. A frictionless bed creeps for seconds at a kinetic energy
    # 40-200 times the settled limit (measured: 0.02-0.1 J at 1.7 s against a limit of 5.2e-4 J,
    # 11 937 grains), so the viscous damping comes on below 1e3 x the limit, once the pour has
    # collapsed (1e5 x the limit switched it on during the pour, whose grains then fell at the
    # damped terminal speed g / 20 s^-1 = 0.5 m/s: too slow to settle within settle_max)
    # settle_max 8 s, damp_rate 40 /s: with the defaults (4 s, 20 /s) the frictionless settle of
    # packing 0 failed once (its message was not kept) and in the retry its KE was still 4x the
    # limit after ~1.5 s of simulated time
    "d25_dense": dict(DENSE_BED),  # the dense fill of the paperbed profile, untapped
    "d10_dense": {"dense": 1, "phi_fill": 0.65, "damp_from": 1e3},
    "d25_E1e9": {"delta": 0.025, "E": 1e9},  # a 10x stiffer grain (dt follows)
}

# hypotheses: (packing set, drag variables); the drag also gets the packing set's variables
HYPOTHESES = {
    "paper": ("d10", {}),
    "d25": ("d25", {}),
    "d25_dense": ("d25_dense", {}),
    "d25_tether3d": ("d25", {"tether3d": 1}),
    "paper_tether3d": ("d10", {"tether3d": 1}),
    "d25_no_tdamp": ("d25", {"tangential_damping": 0}),
    "d25_limit_force": ("d25", {"limit_force": 1}),
    "d25_hooke": ("d25", {"hooke": 1}),
    "d25_E1e9": ("d25_E1e9", {}),
    "d25_dense_tether3d": ("d25_dense", {"tether3d": 1}),
    "paper_dense": ("d10_dense", {}),
    # on the paper's bed (the paperbed profile's packings, shared: --packings-from): an intruder
    # that does not spin; a higher grain friction (30 degrees against Table 1's 19.8); rolling
    # resistance (cdt, mu_r 0.1; no contact history, so the same packings restart with it)
    "paperbed_rotate_no": ("d25_dense", {"rotate": "no"}),
    "paperbed_phi30": ("d25_dense", {"phi_gg": 30}),
    "paperbed_roll0.1": ("d25_dense", {"mu_roll": 0.1, "roll_model": "cdt"}),
}

# cheapest informative first: the 25 mm bed has ~11 000 grains and a 2.5x longer timestep
ORDER = [
    "d25",
    "d25_tether3d",
    "d25_dense",
    "d25_no_tdamp",
    "d25_hooke",
    "d25_limit_force",
    "d25_E1e9",
    "d25_dense_tether3d",
    "paper",
    "paper_tether3d",
    "paper_dense",
    "paperbed_rotate_no",
    "paperbed_phi30",
    "paperbed_roll0.1",
]


@dataclass(frozen=True)
class Job:
    hypothesis: str | None  # None: a settle
    packing_set: str
    packing: int
    k: float | None = None
    v: float | None = None

    @property
    def key(self) -> str:
        p = f"p{self.packing:02d}"
        if self.hypothesis is None:
            return f"packings/{self.packing_set}/{p}"
        return f"{self.hypothesis}/k{self.k:g}_v{self.v:g}/{p}"

    @property
    def stage(self) -> str:
        return "settle" if self.hypothesis is None else "drag"


def settle_job(pset: str, p: int) -> Job:
    return Job(None, pset, p)


def jobs_for(
    hypotheses: list[str],
    packings: int,
    archived: set[str],
    cases: list[tuple[float, float]] = CASES,
) -> list[Job]:
    """Missing drags, and before them the settles they need (packing by packing, so the
    first packing of every hypothesis comes before the second of any)."""
    out: list[Job] = []
    for p in range(packings):
        for h in hypotheses:
            pset, _ = HYPOTHESES[h]
            drags = [Job(h, pset, p, k, v) for k, v in cases]
            drags = [d for d in drags if d.key not in archived]
            if not drags:
                continue
            s = settle_job(pset, p)
            if s not in out:
                out.append(s)
            out.extend(drags)
    return out


class Reconcile:
    def __init__(
        self, root: Path, archive_dir: Path, ranks: int = 1, packings_from: Path | None = None
    ):
        self.root = Path(root).resolve()
        self.archive = Path(archive_dir).resolve()
        self.ranks = ranks
        # a study whose finished packings are taken where they were settled with exactly the
        # variables a packing set needs (intruder.study.runner.Study.adopt_packings' rule)
        self.donor = Study(packings_from) if packings_from is not None else None
        self._settle_locks: dict[str, threading.Lock] = {}
        self._settle_failed: dict[str, str] = {}  # packing key -> why its settle failed
        self._lock = threading.Lock()

    def variables(self, job: Job) -> dict:
        pset_vars = dict(PACKING_SETS[job.packing_set])
        v = {"setup": "parametric", **pset_vars}
        if job.hypothesis is None:
            v.update(packing_seeds(job.packing))
            return v
        _, drag_vars = HYPOTHESES[job.hypothesis]
        v.update(DRAG_DEFAULTS)
        v.update(drag_vars)
        v.update(
            {
                "K": job.k,
                "V": job.v,
                "packing": self.root
                / settle_job(job.packing_set, job.packing).key
                / "packing.restart",
            }
        )
        return v

    def settled(self, job: Job) -> bool:
        import json

        folder = self.root / job.key
        path = folder / "meta.json"
        meta = json.loads(path.read_text()) if path.exists() else {}
        return meta.get("status") == "ok" and (folder / "packing.restart").exists()

    def execute(self, job: Job) -> dict:
        folder = self.root / job.key
        if job.hypothesis is not None and archive.has(self.archive, job.key):
            return {"status": "ok", "skipped": True}  # another runner finished it meanwhile
        if job.hypothesis is None:
            with self._lock:
                lock = self._settle_locks.setdefault(job.key, threading.Lock())
            with lock:
                if self.settled(job) or self._adopt(job):
                    return {"status": "ok", "skipped": True}
                return self._run(job, folder)
        settle = settle_job(job.packing_set, job.packing)
        with self._lock:
            lock = self._settle_locks.setdefault(settle.key, threading.Lock())
        with lock:  # wait for a settle another worker is running
            failed = self._settle_failed.get(settle.key)
            if failed is None and not self.settled(settle) and not self._adopt(settle):
                meta = self._run(settle, self.root / settle.key)
                if meta.get("status") != "ok":
                    # said once, with LIGGGHTS' own message; the packing's other drags are not
                    # run (they would settle the same packing again, and fail the same way)
                    failed = self._settle_failed[settle.key] = meta.get("error") or meta.get(
                        "status"
                    )
        if failed is not None:
            return {"status": "failed", "error": f"packing {settle.key} failed: {failed}"}
        if not self.settled(settle):
            return {"status": "failed", "error": f"packing {settle.key} failed"}
        return self._run(job, folder)

    def _adopt(self, settle: Job) -> bool:
        """Copy the donor study's packing if its settle had exactly this job's variables."""
        if self.donor is None:
            return False
        import shutil
        from .runner import Run

        run = Run(settle.packing)
        if not self.donor.is_done(run):
            return False
        meta = read_json(self.donor.root / run.key / "meta.json")
        theirs = {k: v for k, v in meta.get("variables", {}).items() if k not in ("inputs", "out")}
        if theirs != {k: str(v) for k, v in self.variables(settle).items()}:
            return False
        target = self.root / settle.key
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(self.donor.root / run.key, target)
        return True

    def _run(self, job: Job, folder: Path) -> dict:
        import shutil

        if folder.exists():
            shutil.rmtree(folder)
        meta = run_stage(
            job.stage, folder, self.variables(job), ranks=self.ranks, driver=CPU_WRAPPER
        )
        cpu = 0.0
        for f in folder.glob("cpu_time_rank*.txt"):
            t = read_summary(f)
            cpu += float(t.get("user_s", 0.0)) + float(t.get("system_s", 0.0))
        meta["cpu_time_s"] = cpu
        if meta["status"] == "ok":
            archive.save(
                self.archive,
                job.key,
                folder,
                extra={
                    "hypothesis": job.hypothesis,
                    "packing_set": job.packing_set,
                    "packing": job.packing,
                    "cpu_time_s": cpu,
                },
            )
        return meta

    def run(
        self,
        hypotheses: list[str],
        packings: int,
        jobs: int = 1,
        out=None,
        settle_only: bool = False,
        cases: list[tuple[float, float]] = CASES,
    ) -> int:
        """Run the missing drags (and the packings they read), `jobs` at a time; returns the
        number of failed runs. Progress (a tqdm bar and one line per finished run) to `out`
        (default stderr)."""
        from tqdm import tqdm

        out = sys.stderr if out is None else out
        todo = jobs_for(hypotheses, packings, archive.keys(self.archive), cases)
        if (
            settle_only
        ):  # only the packings the missing drags need (while the drags wait for a build)
            todo = [j for j in todo if j.hypothesis is None]
        # a settle whose archive exists but whose packing.restart is gone must be rerun only
        # if drags still need it: jobs_for lists it only then; drags call it themselves
        work = todo if settle_only else [j for j in todo if j.hypothesis is not None]
        what = (
            "packings to settle"
            if settle_only
            else f"drags ({len(todo) - len(work)} packings they read)"
        )
        bar = tqdm(
            total=len(work),
            desc=f"{len(work)} {what}",
            unit="run",
            file=out,
            dynamic_ncols=False,
            ncols=100,
            ascii=not getattr(out, "isatty", lambda: False)(),
        )
        failed = 0

        def one(job: Job):
            nonlocal failed
            meta = self.execute(job)
            with self._lock:
                failed += meta.get("status") != "ok"
                status = (
                    meta.get("status")
                    if meta.get("status") == "ok"
                    else f"FAILED: {meta.get('error')}"
                )
                bar.update(1)
                bar.write(
                    f"[{bar.n}/{len(work)}] {job.key}: {status}  ({meta.get('wall_time_s', 0):.0f} s "
                    f"x {self.ranks} rank(s))",
                    file=out,
                )

        try:
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                list(pool.map(one, work))
        finally:
            bar.close()
        return failed


PAPER = {"mean_T_N": 400.0, "traverse_ratio": 0.5, "extension_m": 1.9}
# the default deck (delta = 10 mm), laptop study, packing 0 (docs/study.md): mean T 25 N,
# traverse ratio 0.89, the 8 m/s, 1 kN/m drag's largest T about 80 N (T/k 0.08 m)
DEFAULT_DECK = {"mean_T_N": 25.0, "traverse_ratio": 0.89, "extension_m": 0.08}


def _ms(values) -> tuple[float, float, int]:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return float("nan"), float("nan"), 0
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else float("nan"), len(v)


def _f(t, scale=1.0, digits=3):
    m, s, n = t
    if not np.isfinite(m):
        return "—"
    out = f"{m * scale:.{digits}g}"
    if np.isfinite(s):
        out += f" ± {s * scale:.2g}"
    return out + f" ({n})"


def table(archive_dir: Path, hypotheses: list[str] | None = None) -> str:
    """The measured hypothesis table (markdown) from the archive: per hypothesis the three
    statements of the paper (mean T, traverse ratio, Fig. 5 extension), the F_intr readings
    and the measured cost; mean ± sd (number of packings)."""
    df = archive.study_measures(archive_dir)
    if df.empty:
        return "(no archived drag)\n"
    df["hypothesis"] = df["key"].str.split("/").str[0]
    keys = archive.keys(archive_dir)
    columns = [
        "hypothesis",
        "mean T (0.25 m/s, 1 kN/m) [N]",
        "traverse ratio t(100)/t(1) at 0.25 m/s",
        "8 m/s, 1 kN/m: traverse [s] / max T/k [m] / T/k at 0.22 s [m]",
        "mean T at 8 m/s, 1 / 100 kN/m [N]",
        "share of T (0.25 m/s, 1 kN/m): Eq. 4 / dashpot / neighbours",
        "W_bulk/W_spring by the dissipation reading, 0.25 / 8 m/s (1 kN/m)",
        "the same at 32 m/s, 1 / 100 kN/m (Fig. 9b's fast end; where run)",
        "drags",
        "core-h (CPU): its drags + the packings of its set (shared with the set's other hypotheses)",
    ]
    rows = [
        [
            "the paper",
            f"{PAPER['mean_T_N']:.0f}",
            f"{PAPER['traverse_ratio']}",
            "≥ 0.26 / ~1.9 / ~1.9",
            "—",
            "small / — / —",
            "60-100 %",
            "slightly above 60 %",
            "—",
            "—",
        ]
    ]
    for h in hypotheses or ORDER:
        g = df[df["hypothesis"] == h]
        if g.empty:
            continue

        def case(k, v):
            return g[(g["K"] == k) & (g["V"] == v)]

        c1, c100, f1, f100, x1, x100 = (
            case(1000, 0.25),
            case(100000, 0.25),
            case(1000, 8.0),
            case(100000, 8.0),
            case(1000, 32.0),
            case(100000, 32.0),
        )
        # the traverse ratio per packing (same packing for both stiffnesses), then mean +- sd
        both = (
            c1.set_index("packing")["traverse_time_s"]
            .to_frame("t1")
            .join(c100.set_index("packing")["traverse_time_s"].to_frame("t100"), how="inner")
        )
        ratio = _ms((both["t100"] / both["t1"]).tolist())
        ext22 = [x for x in f1.get("extension_at_0.22_s_m", pd.Series(dtype=float)).tolist()]
        ext_txt = (
            _f(_ms(ext22)) if any(np.isfinite(x) for x in ext22 if x is not None) else "drag over"
        )
        share = " / ".join(
            _f(_ms(c1[c].tolist()), digits=2) if c in c1 else "—"
            for c in ("share_eq4", "share_damping", "share_neighbours")
        )
        wdis = " / ".join(
            _f(_ms(c[col].tolist()), 100, 2) if col in c else "—"
            for c, col in ((c1, "w_bulk_fraction_dissipation"), (f1, "w_bulk_fraction_dissipation"))
        )
        wfast = " / ".join(
            _f(_ms(c["w_bulk_fraction_dissipation"].tolist()), 100, 2)
            if "w_bulk_fraction_dissipation" in c
            else "—"
            for c in (x1, x100)
        )
        pset = HYPOTHESES[h][0]
        settle_keys = [k for k in keys if k.startswith(f"packings/{pset}/")]
        settle_ch = 0.0
        for k in settle_keys:
            settle_ch += archive.core_hours(archive.load(archive_dir, k))
        rows.append(
            [
                h,
                _f(_ms(c1["mean_tension_N"].tolist())),
                _f(ratio, digits=2),
                f"{_f(_ms(f1['traverse_time_s'].tolist()), digits=2)} / "
                f"{_f(_ms(f1['max_extension_m'].tolist()), digits=2)} / {ext_txt}",
                f"{_f(_ms(f1['mean_tension_N'].tolist()))} / {_f(_ms(f100['mean_tension_N'].tolist()))}",
                share,
                wdis,
                wfast,
                f"{len(g)}",
                f"{g['core_h'].sum():.3f} drags + {settle_ch:.3f} for {len(settle_keys)} packing(s)",
            ]
        )
    return tables.markdown(rows, columns=columns)


def packing_table(archive_dir: Path) -> str:
    """Settled packings: grains, solid fraction, stress at the intruder, cost."""
    rows = []
    for k in sorted(archive.keys(archive_dir)):
        if not k.startswith("packings/"):
            continue
        r = archive.load(archive_dir, k)
        s = r["summary"]
        rows.append(
            [
                k[len("packings/") :],
                f"{s.get('grains', float('nan')):.0f}",
                f"{s.get('solid_fraction_window', float('nan')):.3f}",
                f"{s.get('vertical_stress_at_intruder_Pa', float('nan')):.0f}",
                f"{s.get('intruder_depth_m', float('nan')):.3f}",
                f"{s.get('settle_time_s', float('nan')):.2f}",
                f"{archive.core_hours(r):.3f}",
                f"{r['meta'].get('wall_time_s', float('nan')):.0f}",
            ]
        )
    return tables.markdown(
        rows,
        columns=[
            "packing",
            "grains",
            "solid fraction (window)",
            "σ_zz at the intruder [Pa]",
            "depth [m]",
            "settle [s simulated]",
            "core-h (CPU)",
            "wall [s]",
        ],
    )


def figure(archive_dir: Path, out: Path) -> Path | None:
    """Bars of the three statements per hypothesis (mean ± sd over packings, the number of
    packings on each bar) against the paper's values (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = archive.study_measures(archive_dir)
    if df.empty:
        return None
    df["hypothesis"] = df["key"].str.split("/").str[0]
    hyps = [h for h in ORDER if (df["hypothesis"] == h).any()]
    stats = {"T": [], "ratio": [], "ext": []}
    for h in hyps:
        g = df[df["hypothesis"] == h]
        c1 = g[(g["K"] == 1000) & (g["V"] == 0.25)]
        c100 = g[(g["K"] == 100000) & (g["V"] == 0.25)]
        f1 = g[(g["K"] == 1000) & (g["V"] == 8.0)]
        both = (
            c1.set_index("packing")["traverse_time_s"]
            .to_frame("a")
            .join(c100.set_index("packing")["traverse_time_s"].to_frame("b"), how="inner")
        )
        stats["T"].append(_ms(c1["mean_tension_N"].tolist()))
        stats["ratio"].append(_ms((both["b"] / both["a"]).tolist()))
        stats["ext"].append(_ms(f1["max_extension_m"].tolist()))
    panels = [
        (key, label, PAPER[pk], DEFAULT_DECK[pk])
        for key, label, pk in (
            ("T", "mean T at (0.25 m/s, 1 kN/m) (N)", "mean_T_N"),
            ("ratio", "traverse time 100 / 1 kN/m at 0.25 m/s", "traverse_ratio"),
            ("ext", "8 m/s, 1 kN/m: max T/k (m)", "extension_m"),
        )
        if any(np.isfinite(x[0]) for x in stats[key])
    ]
    if not panels:
        return None
    from .. import plotstyle

    plotstyle.use_style()
    fig, axes = plt.subplots(
        1, len(panels), figsize=plotstyle.size("double", 0.5), layout="constrained", squeeze=False
    )
    axes = axes[0]
    colour = plotstyle.ordered_colours(4)[1]
    for ax, (key, label, paper, default) in zip(axes, panels):
        m = [x[0] for x in stats[key]]
        sd = [x[1] if np.isfinite(x[1]) else 0.0 for x in stats[key]]
        ax.bar(
            range(len(hyps)),
            [x if np.isfinite(x) else 0 for x in m],
            yerr=sd,
            capsize=2,
            color=colour,
        )
        for i, x in enumerate(stats[key]):
            if np.isfinite(x[0]):
                ax.text(i, x[0] + sd[i], f"{x[2]}", ha="center", va="bottom", fontsize="x-small")
        ax.axhline(paper, ls="--", color="k", lw=1, label="the paper")
        ax.axhline(default, ls=":", color="0.4", lw=1, label="default deck (δ = 10 mm)")
        ax.set_xticks(range(len(hyps)), hyps, rotation=60, ha="right")
        ax.set_ylabel(label)
        ax.set_ylim(
            0, 1.12 * max([paper, default] + [a + b for a, b in zip(m, sd) if np.isfinite(a)])
        )
    axes[-1].legend(loc="center right")
    fig.suptitle("mean ± sd over packings; the number over a bar: packings", fontsize="small")
    plotstyle.panel_letters(axes)
    written = plotstyle.save(fig, Path(out))
    plt.close(fig)
    return written[0]


def partial(root: Path) -> str:
    """Drags still running (meta.json "running"): how far they got and the tension so far.
    Not results (not archived, not used by any table): a progress reading for the notes."""
    import json

    rows = []
    for meta_path in sorted(Path(root).glob("*/k*_v*/p*/meta.json")):
        meta = json.loads(meta_path.read_text())
        series = meta_path.parent / "series.csv"
        if meta.get("status") != "running" or not series.exists():
            continue
        try:
            df = pd.read_csv(series)
        except pd.errors.EmptyDataError:  # just started
            continue
        if df.empty:
            continue
        v = meta["variables"]
        delta = float(v.get("delta", 0.01))
        x0 = float(df["intruder_x_m"].iloc[0])
        w = df[df["intruder_x_m"] >= x0 + 2 * delta]
        travel = float(w["intruder_x_m"].iloc[-1] - (x0 + 2 * delta)) if len(w) else 0.0
        rows.append(
            [
                f"{meta_path.parent.relative_to(root)}",
                f"{df['time_s'].iloc[-1]:.3f}",
                f"{df['tether_x_m'].iloc[-1]:.3f}",
                f"{df['intruder_x_m'].iloc[-1]:.3f}",
                f"{travel:.3f}",
                f"{w['tension_N'].mean() if len(w) else float('nan'):.0f}",
                f"{df['tension_N'].max():.0f}",
            ]
        )
    return tables.markdown(
        rows,
        columns=[
            "drag (running)",
            "simulated [s]",
            "tether [m]",
            "intruder x [m]",
            "travel in the averaging window [m]",
            "mean T there [N]",
            "max T [N]",
        ],
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m intruder.study.hypotheses",
        description="the reconciliation study: hypotheses x the paper's cases",
        epilog="docs/reconciliation.md",
    )
    add_version_option(p)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser(
        "run",
        help="run the missing drags of the hypotheses, archiving each",
        description="run the missing drags of the hypotheses, archiving each",
    )
    r.add_argument(
        "--root", type=Path, required=True, help="working folder (runs/..., not committed)"
    )
    r.add_argument(
        "--archive", type=Path, required=True, help="compact results (results/study/..., committed)"
    )
    r.add_argument("--packings", type=int, default=3, help="packings per case (default 3)")
    r.add_argument(
        "--only",
        help="comma-separated hypotheses (default: all, cheapest first): " + ", ".join(ORDER),
    )
    r.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (default 1)")
    r.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    r.add_argument(
        "--settle-only", action="store_true", help="only the packings the missing drags read"
    )
    r.add_argument("--rates", help="comma-separated drag rates: only the cases at these (e.g. 8)")
    r.add_argument(
        "--packings-from",
        type=Path,
        metavar="STUDY",
        help="take that study's packings where they were settled with a packing set's "
        "exact variables (e.g. runs/paperbed for d25_dense)",
    )
    r.add_argument(
        "--cases",
        help="comma-separated K:V pairs instead of the paper's cases "
        "(e.g. 1000:32,100000:32: the 32 m/s end of Figs. 6b and 9b)",
    )
    s = sub.add_parser(
        "status", help="drags archived per hypothesis", description="drags archived per hypothesis"
    )
    s.add_argument("--archive", type=Path, required=True, help="the study's compact results")
    t = sub.add_parser(
        "table",
        help="the measured hypothesis table (markdown) from the archive",
        description="the measured hypothesis table (markdown) from the archive",
    )
    t.add_argument("--archive", type=Path, required=True, help="the study's compact results")
    t.add_argument(
        "--figure", type=Path, help="also draw the three statements per hypothesis (PNG)"
    )
    t.add_argument(
        "--root", type=Path, help="also list the drags still running there (progress only)"
    )
    a = p.parse_args(argv)
    if a.command == "table":
        print(table(a.archive))
        print(packing_table(a.archive))
        if a.figure:
            figure(a.archive, a.figure)
        if a.root:
            print(partial(a.root))
        return 0
    if a.command == "status":
        keys = archive.keys(a.archive)
        for h in ORDER:
            n = sum(k.startswith(h + "/") for k in keys)
            print(f"{h:22s} {n} drags archived")
        return 0
    hyps = a.only.split(",") if a.only else ORDER
    for h in hyps:
        if h not in HYPOTHESES:
            p.error(f"unknown hypothesis {h!r}; known: {', '.join(ORDER)}")
    cases = (
        CASES
        if not a.rates
        else [c for c in CASES if c[1] in {float(r) for r in a.rates.split(",")}]
    )
    if a.cases:
        cases = [(float(k), float(v)) for k, v in (c.split(":") for c in a.cases.split(","))]
    # SIGTERM/SIGINT/SIGHUP end the LIGGGHTS runs it started (their process groups) before it
    # exits, as the study runner does: a stopped reconciliation leaves no run behind
    end_children_on_signals()
    try:
        return (
            1
            if Reconcile(a.root, a.archive, a.ranks, a.packings_from).run(
                hyps, a.packings, a.jobs, settle_only=a.settle_only, cases=cases
            )
            else 0
        )
    except KeyboardInterrupt:
        print(
            "intruder.study.hypotheses: interrupted; every run it started was ended, the archive "
            "keeps what finished",
            file=sys.stderr,
        )
        return 128 + 2


if __name__ == "__main__":
    raise SystemExit(main())
