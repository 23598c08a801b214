"""The report: ``diagnosis.json`` and ``report.md`` with its figures."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import effects as fx
from .gate import MARGIN, SEEN, seen
from .. import tables
from ..files import write_json_atomic


def _g(value) -> str:
    """A fitted parameter as the report prints it: a number to 3 digits, a word (a variant's
    law) as it is."""
    return f"{value:.3g}" if isinstance(value, (int, float)) else str(value)


def value_words(v: dict) -> str:
    """'= value', or for a value at the edge of the range fitted '>= value' / '<= value' (a
    bound, not a fit)."""
    sign = {"lower": "≥", "upper": "≤"}.get(v.get("bound"), "=")
    return f"{sign} {_g(v['value'])}"


def interval_words(v: dict) -> str:
    """' [low, high] 90 %' of a fitted value ('' without one), and the prior it was widened from."""
    out = ""
    if v.get("interval"):
        lo, hi = v["interval"]
        out += f", {100 * v.get('interval_level', 0.9):.0f} % interval [{_g(lo)}, {_g(hi)}]"
    if v.get("widened_from"):
        a, b = v["widened_from"]
        out += f" (fitted beyond {_g(a)}-{_g(b)})"
    return out


def ranking_rows(ranking: list[dict]) -> list[list[str]]:
    """The ranking table's rows: effect, its fitted parameters (a variant's law as a word) with
    their sd (and its parts: the packing scatter's and the fingerprint's when both are known,
    the recording's measurement error's when not 0), the share of the mismatch it explains,
    its chi2 on the fit packings."""

    def sd(v):
        if "sd" not in v:
            return ""
        parts = (
            f" (packing {v['sd_packing']:.2g}, fingerprint {v['sd_fingerprint']:.2g}"
            + (f", measurement {v['sd_measurement']:.2g}" if v.get("sd_measurement") else "")
            + ")"
            if "sd_packing" in v and "sd_fingerprint" in v
            else ""
        )
        return f" ± {v['sd']:.2g}{parts}"

    rows = []
    for x in ranking:
        par = "; ".join(
            f"{k} {value_words(v)}{sd(v)}{interval_words(v)}" for k, v in x["parameters"].items()
        )
        rows.append(
            [
                x["effect"],
                par or "-",
                f"{x['explained']:.2f}",
                f"{x['evidence']['chi2_fitted']:.1f}",
                {True: "yes", False: "**no**"}.get(x.get("shown"), "-"),
            ]
        )
    return rows


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def write(diagnosis, out: Path) -> None:
    """`out`/diagnosis.json, report.md and its figures, from a finished
    :class:`~intruder.diagnosis.diagnose.Diagnosis` (nothing is computed again)."""
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(
        out / "diagnosis.json", json.loads(json.dumps(diagnosis.summary, default=_json))
    )
    _figures(diagnosis.figures, diagnosis.summary, out)
    (out / "report.md").write_text(markdown(diagnosis.summary) + "\n")


def _figures(fig, result: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .. import plotstyle

    plotstyle.use_style()

    def traces(name, lines, color, label, title, shade=()):
        f, ax = plt.subplots(figsize=plotstyle.size("double", 0.42), layout="constrained")
        for i, y in enumerate(lines):
            ax.plot(fig.t, y, color=color, lw=0.6, label=label if i == 0 else None)
        ax.plot(fig.t, fig.recording, color="k", lw=0.9, label="recording")
        for lo, hi in shade:
            ax.axvspan(lo, hi, color="tab:red", alpha=0.12, lw=0)
        ax.set_xlabel("time since the drag start (s)")
        ax.set_ylabel("tension T (N)")
        ax.set_title(title)
        ax.legend(loc="upper left")
        plotstyle.save(f, out / name)  # NAME.png at 300 dpi and NAME.pdf
        plt.close(f)

    traces(
        "recording_vs_baseline.png",
        fig.baseline,
        "0.6",
        "baseline drags (one per packing)",
        "recording vs the baseline ensemble (shaded: windows that differ)",
        fig.shade,
    )
    if result["ranking"]:
        r = result["ranking"]
        f, ax = plt.subplots(figsize=plotstyle.size("single", 0.9), layout="constrained")
        ax.barh(
            [x["effect"] for x in r][::-1],
            [max(x["explained"], 0) for x in r][::-1],
            color=plotstyle.ordered_colours(3)[1],
        )
        ax.set_xlabel("share of the mismatch (chi2) explained\non the fit packings")
        ax.set_xlim(0, 1)
        plotstyle.save(f, out / "ranking.png")
        plt.close(f)
    if fig.fitted:  # a candidate was rerun on the held-out packings
        traces(
            "recording_vs_fitted.png",
            fig.fitted,
            "tab:orange",
            fig.fitted_label,
            "recording vs the model with the fitted effect",
        )


def markdown(r: dict) -> str:
    t = r["test"]
    lines = [
        "# Mismatch diagnosis",
        "",
        f"Recording: `{r['recording']}`  ",
        f"Setup: {r['setup']} {r['settings'] or '(deck defaults)'}; model {r['model_hash']}; "
        f"baseline ensemble of {r['ensemble']['n']} packings (held out for the gate: "
        f"{r['ensemble']['heldout']}).  ",
        f"Drag start at {r['start_s']:.4f} s; load-cell zero {r['zero_N']:.3g} N; noise "
        f"{r['noise_N']:.3g} N (sd); {r['rate_hz']:.0f} Hz; {r['compared_duration_s']:.3f} s compared; "
        f"position channels {'used' if r['positions_used'] else 'not used'}; spin channel "
        f"{'used' if r.get('spin_used') else 'not used'}.",
        "",
        "## In plain words",
        "",
        plain_words(r),
        "",
        "![recording vs baseline](recording_vs_baseline.png)",
        "",
        "## Mismatch test (calibrated on the ensemble, leave-one-out)",
        "",
    ]
    tests = []
    f, dd = t["tests"].get("feature"), t["tests"].get("direction")
    if f:
        tests.append(
            [
                "feature",
                f["feature"],
                f"z = {f['z']:+.2f}",
                f"{f['loo_max']:.2f}",
                f"{f['inflation']:.2f}",
                f"{f['p_bonferroni']:.3g}",
            ]
        )
    if dd:
        tests.append(
            [
                "effect direction",
                dd["direction"],
                f"t = {dd['t']:+.2f}",
                f"{dd['loo_max']:.2f}",
                "-",
                f"{dd['p_bonferroni']:.3g}",
            ]
        )
    ss = t["tests"]["sumsq"]
    tests.append(
        [
            "z.z",
            "all features",
            f"{ss['statistic']:.1f}",
            f"{ss['loo_max']:.1f}",
            "-",
            f"{ss['p']:.3g}",
        ]
    )
    differ = [
        [
            f["feature"],
            f"{f['recording']:.4g}",
            f"{f['ensemble_mean']:.4g}",
            f"{f['ensemble_sd']:.3g}",
            f"{f['z']:+.1f}",
            "**yes**" if f["off"] else "",
        ]
        for f in r["located"]["features"][:12]
    ]
    lines += [
        *tables.markdown(
            tests,
            columns=[
                "test",
                "most telling",
                "recording",
                "members' LOO max",
                "inflation",
                "p (Bonferroni)",
            ],
        ).splitlines(),
        "",
        f"Verdict: **{t['verdict']}** (p = {t['p']:.3g} over the tests on which the recording lies "
        f"beyond every member, times the three families; a mismatch needs p < 0.05).",
        "",
        "## Features that differ most",
        "",
        *tables.markdown(
            differ, columns=["feature", "recording", "baseline mean", "sd", "z", "off"]
        ).splitlines(),
    ]
    det = r.get("detectability")
    if det:
        lines += [
            "",
            "## What this setup can show (the model alone)",
            "",
            f"For each effect at the magnitudes of its fingerprint table: the t that its direction's "
            f"test gives on average for a recording carrying it (the paired drags' shift, without "
            f"the bias of their scatter, over the members' spread along it) and the chance that "
            f"this test alone calls a mismatch (t > {det['critical_t']:.2f} with {det['n']} "
            f"packings); then how many of the table's paired drags the whole test calls a mismatch, "
            f"each judged as a recording against the other packings. Bold: at least "
            f"{100 * SEEN:.0f} % of them called.",
            "",
            *tables.markdown(
                detect_rows(det), columns=["effect", "magnitude: expected t, chance; drags called"]
            ).splitlines(),
        ]
    if r["ranking"]:
        lines += [
            "",
            "## Ranking of the effects (fit packings)",
            "",
            *tables.markdown(
                ranking_rows(r["ranking"]),
                columns=["effect", "fitted", "explained", "chi2", "shown"],
            ).splitlines(),
        ]
        g = r["gate"]
        s = g["single"]
        hidden = [x["effect"] for x in r["ranking"] if x.get("shown") is False]
        if hidden:
            lines += [
                "",
                f"Not candidates for the gate, since this setup does not show them at any magnitude "
                f"tried (what this setup can show, above): {', '.join(hidden)}.",
            ]
        if s is None:
            lines += [
                "",
                "![ranking](ranking.png)",
                "",
                "## Claim gate (held-out packings)",
                "",
                f"- {g['reason']}.",
                f"- outcome: **{r['diagnosis']}**",
            ]
            return "\n".join(lines)
        lines += [
            "",
            "![ranking](ranking.png)",
            "",
            "## Claim gate (held-out packings)",
            "",
            f"- {s['effect']}: held-out distance ratio before/after {s['improvement']['ratio']:.2f} "
            f"(paired t {s['improvement']['t']:.2f}, needs > {s['improvement']['critical']:.2f}); "
            f"margin over the runner-up {s['margin'].get('runner_up') or '-'}: "
            f"{_margin(s['margin'])}; residual within the null spread: "
            f"{'yes' if s['residual']['within'] else 'no'}.",
        ]
        if len(s["margin"].get("rivals", ())) > 1:
            lines.append(rival_words(s))
        if s["margin"].get("pointers"):
            lines.append(pointer_words(s))
        if g["pair"]:
            pj = g["pair"]
            lines.append(
                f"- pair {' + '.join(pj['effects'])}: ratio {pj['improvement']['ratio']:.2f} "
                f"(t {pj['improvement']['t']:.2f}); over the best single effect: "
                f"{_margin(pj['margin'])}; residual within: {'yes' if pj['residual']['within'] else 'no'}."
            )
        looks = g.get("looks", [])
        if len(looks) > 1:
            lines.append(
                "- looks (a narrow call is judged again with more held-out packings; each look's "
                "improvement and margin tests at the level that keeps two looks at alpha = 0.05): "
                + "; ".join(
                    f"{len(x['heldout'])} packings: {x['effect']}, t {x['t']:.2f} (needs > "
                    f"{x['critical']:.2f}), margin {_look_margin(x)}, residual p "
                    f"{x['residual_p']:.3g}: {x['outcome']}"
                    for x in looks
                )
                + "."
            )
        lines += [f"- outcome: **{r['diagnosis']}**", "", "![fitted](recording_vs_fitted.png)"]
    return "\n".join(lines)


def detect_rows(det: dict) -> list[list[str]]:
    """The detectability table's rows: per effect, each magnitude of its table with the
    direction test's expected t and chance, and the whole test's calls (bold: :func:`seen`)."""
    rows = []
    for name, pts in det["effects"].items():
        cells = []
        for x in sorted(pts, key=lambda x: x["value"]):
            w = (
                f"{_g(x['value'])}: t {x['expected_t']:.1f}, {100 * x['power']:.0f} %"
                if np.isfinite(x["expected_t"])
                else f"{_g(x['value'])}: -"
            ) + f", {x['calls']}/{x['packings']}"
            cells.append(f"**{w}**" if seen(x) else w)
        rows.append([name, "; ".join(cells)])
    return rows


def unseen(det: dict | None) -> list[str]:
    """The physics this setup does not show at any magnitude of its tables (no variant
    :func:`seen` anywhere), with the range of magnitudes tried."""
    if not det:
        return []
    by = {}
    for name, pts in det["effects"].items():
        by.setdefault(fx.EFFECTS[name].physics, []).extend(pts)
    out = []
    for physics, pts in by.items():
        if pts and not any(seen(x) for x in pts):
            vals = sorted(x["value"] for x in pts)
            out.append(
                f"{physics} ({_g(vals[0])}-{_g(vals[-1])})"
                if len(vals) > 1
                else f"{physics} ({_g(vals[0])})"
            )
    return out


def _margin(margin: dict) -> str:
    """The margin: the recording's position between the runner-up (-1) and the candidate (+1),
    the distance ratio and the lead's paired t."""
    if "t" not in margin:  # judged without a runner-up
        return "no runner-up"
    return (
        f"position {margin['position']:.2f} (needs >= {MARGIN:g}), distance ratio "
        f"{margin['ratio']:.2f}, paired t {margin['t']:.2f} (needs > {margin['critical']:.2f})"
    )


def rival_words(single: dict) -> str:
    """The margin over each close competitor the gate judged the candidate against
    (:func:`intruder.diagnosis.gate.competitors`), as one line of the report."""
    return (
        "- the margin over each close competitor (the runner-up above is the binding one): "
        + "; ".join(f"{x['runner_up']}: {_margin(x)}" for x in single["margin"]["rivals"])
        + "."
    )


def pointer_words(single: dict) -> str:
    """The features that place the recording between the gate's candidate and its runner-up
    (:func:`intruder.diagnosis.gate.pointers`), as one line of the report."""
    m = single["margin"]
    return (
        f"- what places the recording between {single['effect']} (+) and {m['runner_up']} (-), "
        "each feature's term of the position (recording; candidate's, runner-up's held-out "
        "mean): "
        + "; ".join(
            f"{x['feature']} {x['term']:+.2f} ({x['recording']:.4g}; {x['candidate']:.4g}, "
            f"{x['runner_up']:.4g})"
            for x in m["pointers"]
        )
        + "."
    )


def _look_margin(look: dict) -> str:
    t = look.get("margin_t")
    return f"position {look['margin_position']:.2f}, ratio {look['margin']:.2f}" + (
        "" if t is None else f" (t {t:.2f})"
    )


def plain_words(r: dict) -> str:
    if not r["mismatch"]:
        hidden = unseen(r.get("detectability"))
        return (
            "The recording is within the scatter the model shows from one packing of the grains "
            "to the next (the test is calibrated on the packings themselves, with no assumption "
            "about how that scatter is distributed), so no missing physics is claimed and "
            "nothing was fitted."
            + (
                f" This does not rule out what this setup cannot show: of the model's own drags with "
                f"{', '.join(hidden)}, the test calls fewer than {100 * SEEN:.0f} % a mismatch at "
                f"every one of those magnitudes."
                if hidden
                else ""
            )
        )
    off = [f["feature"] for f in r["located"]["features"] if f["off"]]
    wins = [w for w in r["located"]["windows"] if w["off"]]
    where = (
        ", mostly in " + ", ".join(f"{w['t_from_s']:.2f}-{w['t_to_s']:.2f} s" for w in wins)
        if wins
        else ""
    )
    what = (
        f"in {len(off)} statistic(s) ({', '.join(off[:5])}){where}"
        if off
        else "in no single statistic beyond the scatter, but in many together"
    )
    fb, fa = r["fit_before"], r["fit_after"]
    if r["diagnosis"] == "unidentified":
        c = ", ".join(f"{x['effect']} ({100 * x['explained']:.0f} %)" for x in r["candidates"])
        if (r.get("gate") or {}).get("single", True) is None:
            return (
                f"The recording differs from the model {what}. No effect that this setup can show "
                f"explains it (the effects that explain some of it are ones whose own drags the test "
                f"does not tell from the null's), so none is named: the missing physics is probably "
                f"outside the library. Candidates, with the share of the mismatch each explains on "
                f"the fit packings: {c}."
            )
        return (
            f"The recording differs from the model {what}. No effect of the library passes the "
            f"claim gate on held-out packings (significant improvement, a clear margin over the "
            f"runner-up, and a residual within the scatter), so none is named: the missing physics "
            f"is probably outside the library, or several effects act at once. Candidates, with "
            f"the share of the mismatch each explains on the fit packings: {c}."
        )
    names = r["diagnosis"].split("+")
    variants = r.get("variant", r["diagnosis"]).split("+")  # the fitted variant of each (its words)
    words = "; ".join(f"**{n}**: {fx.EFFECTS[v].words}" for n, v in zip(names, variants))

    def one(k, v):
        unit = " " + v["unit"] if v.get("unit") not in ("", "-", None) else ""
        if v.get("bound"):
            return (
                f"{k} {value_words(v)}{unit}: the fit sits at the edge of the range it was given, so this is "
                f"a bound, not a value"
            )
        within = (
            f", {100 * v.get('interval_level', 0.9):.0f} % interval {_g(v['interval'][0])}-{_g(v['interval'][1])}"
            if v.get("interval")
            else ""
        )
        return f"{k} ≈ {_g(v['value'])}{unit}{within}"

    par = "; ".join(one(k, v) for k, v in r["fitted"].items())
    both = "two effects at once" if len(names) > 1 else "the effect"
    return (
        f"The recording differs from the model {what}. The best explanation is {both} {words} "
        f"({par}). Rerun on packings not used to fit, the mismatch measure falls from "
        f"{fb['chi2']:.0f} to {fa['chi2']:.0f} and what remains is within the packing-to-packing "
        f"scatter."
    )
