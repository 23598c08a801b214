"""Every command's interface: help text on every subcommand and option, and --version (the
package's one version, VERSION)."""
import argparse

import pytest

import intruder
from intruder.diagnosis import diagnose
from intruder.paper import figure_chains, report
from intruder.study import hypotheses, runner

MAINS = {
    "intruder-study": runner.main,
    "intruder-report": report.main,
    "intruder-diagnose": diagnose.main,
    "intruder-figure-chains": figure_chains.main,
    "python -m intruder.study.hypotheses": hypotheses.main,
}


class _Parsed(Exception):
    pass


def parser_of(main) -> argparse.ArgumentParser:
    """The parser a command's main() builds (caught when it parses)."""
    original = argparse.ArgumentParser.parse_args

    def catch(self, *args, **kwargs):
        raise _Parsed(self)

    argparse.ArgumentParser.parse_args = catch
    try:
        main([])
    except _Parsed as e:
        return e.args[0]
    finally:
        argparse.ArgumentParser.parse_args = original
    raise AssertionError(f"{main} parsed no arguments")


def undocumented(parser: argparse.ArgumentParser, where: str = "") -> list[str]:
    """Options, positionals and subcommands of `parser` (and its subparsers) without help."""
    missing = []
    for action in parser._actions:
        name = "/".join(action.option_strings) or action.dest
        if isinstance(action, argparse._SubParsersAction):
            helped = {a.dest: a.help for a in action._choices_actions}
            for sub, p in action.choices.items():
                if not helped.get(sub):
                    missing.append(f"{where}{sub}")
                missing += undocumented(p, f"{where}{sub} ")
        elif not action.help or action.help == argparse.SUPPRESS:
            missing.append(f"{where}{name}")
    return missing


@pytest.mark.parametrize("name", MAINS)
def test_every_subcommand_and_option_has_help(name):
    parser = parser_of(MAINS[name])
    assert parser.prog == name and parser.description
    assert undocumented(parser) == []


def test_the_help_check_finds_an_option_without_help():
    p = argparse.ArgumentParser()
    p.add_argument("--out", help="where")
    p.add_argument("--jobs")
    sub = p.add_subparsers(dest="command")
    sub.add_parser("run", help="run it").add_argument("--fast")
    sub.add_parser("quiet")
    assert undocumented(p) == ["--jobs", "run --fast", "quiet"]


@pytest.mark.parametrize("name", MAINS)
def test_every_command_prints_the_packages_version(name, capsys):
    with pytest.raises(SystemExit) as stop:
        MAINS[name](["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"{name} {intruder.__version__}\n"
    version = (
        (intruder.paths.CHECKOUT / "VERSION").read_text().strip()
        if intruder.paths.CHECKOUT
        else None
    )
    assert version in (None, intruder.__version__)
