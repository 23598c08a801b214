"""What the decks (inputs/*.in) declare and accept: their ``variable NAME index DEFAULT``
lines, their ``error unless_numbers`` rules, numbers as the C++ side parses them, the drag
limits the timestep resolves, and what a finished run's summary holds.

The decks are the one source of every default of a run (K, V, the material, the set-ups'
geometry); the Python side reads them here rather than repeating them.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

from .paths import find_inputs


def deck_lines(path: Path) -> list[str]:
    """The commands of a deck, continuation lines (``&``) joined, comments dropped."""
    lines, pending = [], ""
    for raw in Path(path).read_text().splitlines():
        line = raw.split("#", 1)[0].rstrip()
        if line.endswith("&"):
            pending += line[:-1] + " "
            continue
        lines.append(pending + line)
        pending = ""
    return lines


def deck_variables(inputs: Path | None = None, setup: str | None = None) -> dict[str, str]:
    """Every ``variable NAME index DEFAULT`` of the decks: name -> default. With `setup`, the
    defaults of that set-up's file win (a set-up file is read before the others)."""
    folder = Path(inputs or find_inputs())
    files = sorted(folder.glob("*.in"))
    if setup is not None:
        files = [f for f in files if f.name == f"setup_{setup}.in"] + [
            f for f in files if not f.name.startswith("setup_")
        ]
    out: dict[str, str] = {}
    for f in files:
        for line in deck_lines(f):
            w = line.split()
            if len(w) >= 4 and w[0] == "variable" and w[2] == "index":
                out.setdefault(w[1], w[3])
    return out


def deck_names(inputs: Path | None = None) -> set[str]:
    """Every ``variable NAME index`` the decks declare: the names ``--set`` may give."""
    return set(deck_variables(inputs))


def deck_defaults(setup: str, inputs: Path | None = None) -> dict[str, str]:
    """The default of every ``variable NAME index VALUE`` a drag of `setup` reads, as LIGGGHTS
    takes it: the first definition wins, in the order drag.in reads the decks (its own lines up
    to ``include setup_<setup>.in``, that file, then the rest of drag.in, derived.in and
    material.in). Values are strings; a setup without its deck has none of its own."""
    inputs = Path(inputs or find_inputs())
    out: dict[str, str] = {}

    def read(name):
        f = inputs / name
        for line in deck_lines(f) if f.exists() else []:
            w = line.split()
            if len(w) >= 4 and w[0] == "variable" and w[2] == "index":
                out.setdefault(w[1], w[3])
            elif len(w) >= 2 and w[0] == "include" and "setup_${setup}" in w[1]:
                read(f"setup_{setup}.in")

    for name in ("drag.in", "derived.in", "material.in"):
        read(name)
    return out


_RULE = re.compile(
    r"^(?:(?P<lo>[-+.\d][^<]*)(?P<lop><=?))?(?P<name>[A-Za-z_]\w*)(?P<int>:int)?"
    r"(?:(?P<op><=|>=|<|>)(?P<bound>.+)|=(?P<choices>.+))?$"
)


def deck_rules(
    inputs: Path | None = None, setup: str | None = None
) -> dict[str, list[tuple[str, str]]]:
    """The decks' ``error unless_numbers WHERE RULE ...`` checks: name -> [(WHERE, RULE)]; with
    `setup`, those of the other set-ups' files left out."""
    out: dict[str, list[tuple[str, str]]] = {}
    for f in sorted(Path(inputs or find_inputs()).glob("*.in")):
        if setup is not None and f.name.startswith("setup_") and f.name != f"setup_{setup}.in":
            continue
        for line in deck_lines(f):
            w = line.split()
            if w[:2] == ["error", "unless_numbers"] and len(w) > 3:
                for rule in w[3:]:
                    m = _RULE.match(rule)
                    if m:
                        out.setdefault(m.group("name"), []).append((w[2], rule))
    return out


_DECIMAL = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def parse_number(text: str) -> float | None:
    """`text` as the package's C++ side reads a number (common/parse.h): a decimal number
    whose nearest double is finite; None otherwise ("0x10", "nan", "inf", " 1", "1e999")."""
    if not isinstance(text, str) or not _DECIMAL.match(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def rule_violation(rule: str, text: str) -> str | None:
    """What `text` breaks in the deck rule `rule` ("must be > 0"), as `error unless_numbers`
    says it, or None when it meets it."""
    m = _RULE.match(rule)
    value = parse_number(str(text))
    if value is None:
        return "is not a number: a finite decimal number is expected (e.g. 1000, 0.25 or 1e-3)"
    if value != 0 and abs(value) < 2.2250738585072014e-308:
        return "is below the smallest normal double (2.2e-308): no physical input is that small"
    need, ok = [], True
    if m.group("int"):
        need.append("a whole number")
        ok &= value == math.floor(value)
    if m.group("lo"):
        strict = m.group("lop") == "<"
        need.append(f"{'>' if strict else '>='} {m.group('lo')}")
        ok &= value > float(m.group("lo")) if strict else value >= float(m.group("lo"))
    if m.group("op"):
        op, bound = m.group("op"), float(m.group("bound"))
        need.append(f"{op} {m.group('bound')}")
        ok &= {"<": value < bound, "<=": value <= bound, ">": value > bound, ">=": value >= bound}[
            op
        ]
    if m.group("choices"):
        words = m.group("choices").split("|")
        need.append(", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0])
        ok &= any(value == float(c) for c in words)
    return None if ok else "must be " + " and ".join(need)


def drag_limits(setup: str, variables: dict, inputs: Path | None = None) -> dict:
    """The largest drag rate V and stiffness K the timestep resolves for a set-up with these
    variables (the rest at the decks' defaults), as drag.in and fix virtual/spring check them:
    the tether moves at most 0.1 of the smallest grain diameter per step, and the intruder's
    period on the spring spans at least 10 steps. {"V_max", "K_max", "dt"} [m/s, N/m, s]."""
    v = {**deck_variables(inputs, setup), **{k: str(x) for k, x in variables.items()}}
    num = {k: parse_number(v[k]) for k in ("delta", "spread", "E", "nu", "rho", "dt_frac")}
    if any(x is None for x in num.values()):
        return {}
    r_min = 0.5 * num["delta"] * (1 - num["spread"])
    g_shear = num["E"] / (2 * (1 + num["nu"]))
    t_rayleigh = math.pi * r_min * math.sqrt(num["rho"] / g_shear) / (0.1631 * num["nu"] + 0.8766)
    dt = num["dt_frac"] * t_rayleigh
    mass = num["rho"] * math.pi / 6 * num["delta"] ** 3
    return {"V_max": 0.1 * 2 * r_min / dt, "K_max": mass * (2 * math.pi / (10 * dt)) ** 2, "dt": dt}


def summary_keys(stage: str, inputs: Path | None = None) -> list[str]:
    """The NAME of every ``print "NAME = ..."`` line the deck writes to settle.txt or drag.txt
    unconditionally (in the deck's own order): what a finished run's summary holds."""
    text = (Path(inputs or find_inputs()) / f"{stage}.in").read_text()
    target = f"${{out}}/{stage}.txt"
    return [
        m.group(1)
        for m in re.finditer(r'^print "(\w+) = [^\n]*?(?:file|append) (\S+)', text, re.M)
        if m.group(2) == target
    ]
