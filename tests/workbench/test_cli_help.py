"""The command line's help, as a user of argparse tools expects it: ``--version``, the console
script ``hmv``, a description and an example for every sub-command, defaults and choices shown,
and one spelling of the sweep options (``--sweep-deg``, ``--sweep-range``, ``--sweep-grid``)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

from hmv.registry import REGISTRY
from nonlinear.scenario import SCENARIOS
from workbench.cli import build_parser, main
from workbench.report.__main__ import build_parser as build_report_parser

#: the only options that name the sweep: one angle, a range, a count of sweeps
SWEEP_OPTIONS = {"--sweep-deg", "--sweep-range", "--sweep-grid"}


def sub_parsers(parser: argparse.ArgumentParser, path=()):
    """Every (command path, parser) below ``parser``, ``parser`` itself included."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from sub_parsers(sub, path + (name,))


def old_sweep_spellings(parser: argparse.ArgumentParser) -> list[str]:
    """The options of any parser below ``parser`` that name the sweep otherwise than SWEEP_OPTIONS."""
    found = []
    for path, sub in sub_parsers(parser):
        for action in sub._actions:
            for option in action.option_strings:
                words = option.lstrip("-").split("-")
                if option not in SWEEP_OPTIONS and ("sweep" in words or "sigma" in words or words == ["grid"]):
                    found.append(" ".join(path + (option,)))
    return found


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"python -m workbench {version('hmv-workbench')}"


def test_console_script_hmv_runs_the_same_program():
    script = Path(sys.executable).with_name("hmv")
    if not script.exists():
        pytest.skip("the console script is installed by pip install -e . (not done in this environment)")
    proc = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: hmv ") and "simulate" in proc.stdout and "study" in proc.stdout
    again = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=120)
    assert again.stdout.strip() == f"hmv {version('hmv-workbench')}"


@pytest.mark.parametrize("parser", [build_parser(), build_report_parser()], ids=["workbench", "report"])
def test_every_sub_command_has_a_description_and_an_example(parser):
    paths = []
    for path, sub in sub_parsers(parser):
        paths.append(path)
        assert sub.description and sub.description.strip(), f"{path}: no description"
        epilog = sub.epilog or ""
        assert epilog.startswith("examples:"), f"{path}: no examples in the epilog"
        commands = [line.strip() for line in epilog.splitlines()[1:] if line.startswith("  ") and
                    not line.startswith("      ")]
        assert commands, f"{path}: the epilog lists no command"
        for command in commands:  # each example runs this very sub-command
            assert command.startswith(sub.prog + " "), f"{path}: example {command!r} runs another command"
    if parser.prog == "python -m workbench":   # the walk saw every command, not just the top parser
        assert {("simulate",), ("lpv", "design"), ("lpv", "margins"), ("lpv", "analyze"), ("lpv", "loop"),
                ("study", "montecarlo"), ("study", "sweep"), ("study", "bandwidth"), ("study", "margins"),
                ("designer",)} <= set(paths)


def test_montecarlo_and_sweep_have_help_texts_of_their_own():
    kinds = dict(sub_parsers(build_parser()))
    montecarlo, sweep = kinds[("study", "montecarlo")], kinds[("study", "sweep")]
    assert montecarlo.description != sweep.description and montecarlo.epilog != sweep.epilog
    assert "--param" in sweep.format_help() and "--param" not in montecarlo.format_help()


def test_help_shows_defaults_and_choices():
    kinds = dict(sub_parsers(build_parser()))
    simulate = kinds[("simulate",)].format_help()
    for name in (*REGISTRY, *SCENARIOS):
        assert name in simulate, name
    assert "(default: pd)" in simulate
    assert "(default: 5)" in kinds[("lpv", "margins")].format_help()     # --sweep-grid
    assert "{regional,pdlf}" in kinds[("lpv", "design")].format_help()
    montecarlo = " ".join(kinds[("study", "montecarlo")].format_help().split())
    assert "{serial,processes,dask}" in montecarlo and "reverse_sweep" in montecarlo
    # a default of None (left to the configuration) is never printed
    assert all("default: None" not in sub.format_help() for _, sub in sub_parsers(build_parser()))


def test_report_help_says_what_the_report_holds_and_what_quick_changes():
    text = " ".join(build_report_parser().format_help().split())
    assert "figures 3-14" in text and "claims" in text and "Monte Carlo" in text
    assert "--quick keeps the same code paths with coarse grids" in text


def test_no_old_sweep_spelling_remains():
    assert old_sweep_spellings(build_parser()) == []
    assert old_sweep_spellings(build_report_parser()) == []


def test_the_spelling_check_finds_an_old_spelling():
    """The walk is trusted because it finds old spellings planted two levels down."""
    parser = argparse.ArgumentParser(prog="x")
    kinds = parser.add_subparsers().add_parser("a").add_subparsers()
    planted = kinds.add_parser("b")
    for option in ("--sigma", "--sigma-deg", "--sweep", "--grid", "--sweep-deg", "--sweep-grid", "--frequency-range"):
        planted.add_argument(option)
    assert old_sweep_spellings(parser) == ["a b --sigma", "a b --sigma-deg", "a b --sweep", "a b --grid"]


def test_readme_command_lines_parse():
    """Every ``hmv`` line of the README's command-line section is accepted by the parser."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Command line", 1)[1].split("\n## ", 1)[0]
    lines = [line.split("#")[0].split() for line in section.splitlines() if line.startswith("hmv ")]
    assert len(lines) >= 14
    parser = build_parser("hmv")
    for words in lines:
        words = [w for w in words[1:] if not w.startswith("[")]   # optional parts shown in brackets
        words = [w.rstrip("]") for w in words if not w.endswith("]")]
        args = parser.parse_args(words)
        assert callable(args.run), words


#: runs the command line's main() on the given words, then prints which heavy packages were imported
_IMPORTS_PROBE = """
import importlib
import sys
from workbench.cli import build_parser, main
words = sys.argv[1:]
try:
    if words == ["build-every-parser"]:
        build_parser()
    elif words[:1] == ["import"]:
        importlib.import_module(words[1])
    else:
        main(words)
except SystemExit:
    pass
print(" ".join(name for name in ("numba", "cvxpy", "control") if name in sys.modules), file=sys.stderr)
"""


def heavy_imports(*words: str) -> tuple[str, set[str]]:
    """The stdout of ``main(words)`` in a fresh interpreter and the heavy packages it imported."""
    proc = subprocess.run([sys.executable, "-c", _IMPORTS_PROBE, *words], capture_output=True, text=True,
                          timeout=600)
    return proc.stdout, set(proc.stderr.splitlines()[-1].split())


def test_the_import_probe_sees_the_heavy_stack():
    """The probe is trusted because it reports numba and control where they are imported:
    building every command's options needs the controller registry (compiled laws: numba), and
    the margins module imports python-control; the registry itself no longer needs control."""
    assert "numba" in heavy_imports("build-every-parser")[1]
    assert {"numba", "control"} <= heavy_imports("import", "lpv.analysis.margins")[1]


@pytest.mark.parametrize("option", ["--help", "--version"])
def test_help_and_version_import_neither_numba_nor_cvxpy_nor_control(option):
    out, imported = heavy_imports(option)
    assert imported == set()
    assert out.startswith("usage: python -m workbench") if option == "--help" else out.split()[-1] == \
        version("hmv-workbench")
    if option == "--help":   # every command is listed with its summary
        for command in ("simulate", "lpv", "study", "designer"):
            assert f"    {command} " in out, command


@pytest.mark.parametrize("path", [path for path, _ in sub_parsers(build_parser()) if path],
                         ids=" ".join)
def test_every_sub_command_help_runs_from_main(path, capsys):
    """main() builds only the command it runs; each command's --help still shows its own options."""
    with pytest.raises(SystemExit) as done:
        main([*path, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: python -m workbench {' '.join(path)}")
    expected = dict(sub_parsers(build_parser()))[path].format_help()
    assert text == expected

