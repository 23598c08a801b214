"""Post-processing, study runner and mismatch diagnosis of the liggghts-intruder package.

Three products, each a subpackage, over shared modules:

    paths      -- where the driver, the decks and the checkout are; run folders' names (shared)
    decks      -- what the decks declare and accept: defaults, rules, numbers, limits (shared)
    files      -- a run's files: JSON written atomically, readers, checksums, write errors (shared)
    seeds      -- the prime seeds of a packing (shared)
    process    -- child processes: a group each, ended with the runner, watched (shared)
    stage      -- one LIGGGHTS run = one folder with meta.json: run_stage (shared)
    dumps      -- read LIGGGHTS text dumps (per-atom custom dumps and dump local) (shared)
    schema     -- the names of a drag's channels (series.csv, fast.csv) (shared)
    events     -- sticks, slips and tension peaks of a drag's fast series (shared)
    measures   -- the measures of one drag, from its series and its frames (shared)
    archive    -- compact results of finished runs, committed under results/study (shared)
    study      -- the paper's test programme (Table 2) as a resumable study, local or SLURM
    paper      -- the paper's figures and claims table over a study's measures; force chains
    diagnosis  -- compare a load-cell recording with the model, locate, explain, fit

Nothing in the shared modules imports a subpackage; the subpackages do not import each other
(tests/python/test_layers.py checks both).
Run with Debian's interpreter, /usr/bin/python3 (Debian's numpy, pandas, scipy, matplotlib).

``__version__`` is the package's one version number: the ``VERSION`` file of the source
checkout it runs from, else the installed distribution's (which setuptools read from that
file); ``liggghts-intruder --version`` and every command's ``--version`` print it.
"""
from pathlib import Path as _Path


def _version() -> str:
    source = _Path(__file__).resolve().parents[2]
    if (source / "VERSION").is_file() and (source / "inputs" / "drag.in").is_file():
        return (source / "VERSION").read_text().strip()
    from importlib import metadata

    try:
        return metadata.version("liggghts-intruder")
    except metadata.PackageNotFoundError:
        return "unknown"


__version__ = _version()


def add_version_option(parser) -> None:
    """``--version`` on an argparse parser: prints ``PROG VERSION`` and exits 0."""
    parser.add_argument(
        "--version",
        action="version",
        version=f"%(prog)s {__version__}",
        help="print the package's version and exit",
    )
