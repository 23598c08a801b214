"""The layers hold: the three products (intruder.study, intruder.paper, intruder.diagnosis)
never import each other, the shared modules below them import none of them, and on the C++
side nothing in common/ includes a style's header nor a style the driver's.

Every import statement of every module is read with ast (those inside functions too) and
resolved to the module it names; the checks refuse to pass on a parse that found nothing
(every module read, the known edges of the package seen) and are themselves tested on a
deliberately bad import.
"""
import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "postproc" / "intruder"
PRODUCTS = ("study", "paper", "diagnosis")
STYLE_FOLDERS = (
    "fix_virtual_spring",
    "compute_intruder_work",
    "compute_force_chains",
    "compute_intruder_window",
)


def module_name(path: Path) -> str:
    """intruder.x.y of postproc/intruder/x/y.py (a package's __init__.py: intruder.x)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(source: str, name: str, package: bool, known: set[str]) -> set[str]:
    """The modules of the package that the module `name` (`source`) imports, anywhere in it:
    ``import intruder.x``, ``from intruder.x import y``, relative forms resolved against
    `name`; ``from P import y`` counts as an import of P.y when that is a module (`known`)."""
    here = name if package else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                if not base:
                    raise AssertionError(f"{name}: a relative import above the package")
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in known)
    return {m for m in out if m == "intruder" or m.startswith("intruder.")}


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {
        name: imports_of(path.read_text(), name, is_package(path), known)
        for name, path in mods.items()
    }


def layer(module: str) -> str:
    """'study', 'paper' or 'diagnosis' for a module of a product, else 'shared'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in PRODUCTS else "shared"


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import that points across products or up from the shared level."""
    bad = []
    for importer, targets in sorted(graph.items()):
        for target in sorted(targets):
            a, b = layer(importer), layer(target)
            if b != "shared" and a != b:
                what = (
                    "a product imports another"
                    if a != "shared"
                    else "the shared level imports a product"
                )
                bad.append(f"{importer} imports {target} ({what})")
    return bad


def test_the_parse_reads_every_module_and_sees_the_packages_known_edges():
    graph = import_graph()
    on_disk = {module_name(p) for p in PACKAGE.rglob("*.py")}
    assert set(graph) == on_disk and len(graph) > 40
    assert {layer(m) for m in graph} == {"shared", *PRODUCTS}
    # edges of every kind of import statement the package uses
    assert "intruder.archive" in graph["intruder.paper.report"]  # from .. import archive as compact
    assert "intruder.measures" in graph["intruder.archive"]  # from .measures import ...
    assert "intruder.study.runner" in graph["intruder.study.__main__"]  # from .runner import main
    assert "intruder.stage" in graph["intruder.diagnosis.simulator"]  # from ..stage import ...
    assert "intruder.plotstyle" in graph["intruder.diagnosis.report"]  # in a function
    assert sum(len(t) for t in graph.values()) > 150


def test_no_product_imports_another_and_the_shared_level_imports_none():
    bad = violations(import_graph())
    assert not bad, "imports across the layers:\n" + "\n".join(bad)


@pytest.mark.parametrize(
    "module, package, line",
    [
        ("intruder.paper.report", False, "from ..study import archive\n"),
        ("intruder.paper.report", False, "from intruder.study.runner import Study\n"),
        (
            "intruder.study.runner",
            False,
            "def f():\n    from ..diagnosis.simulator import Simulator\n",
        ),
        ("intruder.diagnosis.gate", False, "import intruder.paper.claims\n"),
        ("intruder.archive", False, "from .paper import analysis\n"),
        ("intruder.measures", False, "from . import study\n"),
        ("intruder", True, "from .diagnosis import effects\n"),
    ],
)
def test_a_bad_import_is_found(module, package, line):
    """The check on a module with one import added that breaks the layers: what it finds
    beyond what it finds without that line is that line's import."""
    known = set(modules())
    graph = import_graph()
    before = set(violations(graph))
    path = modules()[module]
    graph[module] = imports_of(path.read_text() + "\n" + line, module, package, known)
    bad = set(violations(graph)) - before
    assert bad and all(b.startswith(f"{module} imports intruder.") for b in bad)


def _includes(path: Path) -> set[str]:
    text = path.read_text()
    return {Path(m).name for m in re.findall(r'^\s*#\s*include\s*"([^"]+)"', text, re.M)}


def _headers(folder: str) -> set[str]:
    return {p.name for p in (REPO / folder).glob("*.h")}


def cpp_violations() -> list[str]:
    style_headers = set().union(*(_headers(f) for f in STYLE_FOLDERS))
    driver_headers = _headers("driver")
    bad = []
    for f in sorted((REPO / "common").glob("*.[ch]*")):
        bad += [
            f"common/{f.name} includes {h} (a style's or the driver's)"
            for h in sorted(_includes(f) & (style_headers | driver_headers))
        ]
    for folder in STYLE_FOLDERS:
        for f in sorted((REPO / folder).glob("*.[ch]*")):
            bad += [
                f"{folder}/{f.name} includes {h} (the driver's)"
                for h in sorted(_includes(f) & driver_headers)
            ]
    return bad


def test_nothing_in_common_includes_a_style_and_no_style_the_driver():
    styles = set().union(*(_headers(f) for f in STYLE_FOLDERS))
    assert {
        "fix_virtual_spring.h",
        "compute_intruder_work.h",
        "compute_force_chains.h",
        "compute_intruder_window.h",
    } <= styles
    assert {"style_registry.h", "restart_guard.h"} <= _headers("driver")
    assert len(list((REPO / "common").glob("*.[ch]*"))) >= 6
    # the includes are read: the registry includes every style, a style includes common's
    assert styles & _includes(REPO / "driver" / "style_registry.cpp") >= {
        "fix_virtual_spring.h",
        "compute_intruder_work.h",
        "compute_force_chains.h",
        "compute_intruder_window.h",
    }
    assert "parse.h" in _includes(REPO / "fix_virtual_spring" / "fix_virtual_spring.cpp")
    bad = cpp_violations()
    assert not bad, "includes across the layers:\n" + "\n".join(bad)
