"""The command line as a whole (issue 25): a cheap parser, shared options, choices from the
registries, help without reStructuredText, one-line usage errors. No test here is timed: the
``--help`` figures are in ``bench/cli_help.py``."""

from __future__ import annotations

import argparse
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from grasspixel.cli import build_parser, main

HEAVY = ("colour", "matplotlib", "scipy", "mitsuba", "drjit", "dask", "distributed", "bpy", "SALib")
#: The commands that show progress bars (and so take --no-progress).
PROGRESS_COMMANDS = ("calibrate", "demo", "display", "measure", "report", "run", "sweep")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {s: a for a in parser._actions for s in a.option_strings}


def test_building_the_parser_imports_no_heavy_module():
    code = ("import sys; from grasspixel.cli import build_parser; build_parser(); "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"building the parser imported {out.stdout.strip()}"


def test_the_heavy_module_check_sees_a_heavy_import():
    # The check above can fail: the same probe after importing the colour stage's API finds colour.
    code = "import sys; import grasspixel.color; grasspixel.color.delta_e00; print('colour' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")})
    assert out.stdout.strip() == "True"


def test_every_command_has_quiet_and_verbose_and_the_progress_ones_no_progress():
    commands = _subparsers()
    assert set(PROGRESS_COMMANDS) <= set(commands)
    for name, parser in commands.items():
        options = _options(parser)
        assert {"-q", "--quiet", "-v", "--verbose"} <= set(options), name
        assert ("--no-progress" in options) == (name in PROGRESS_COMMANDS), name


def test_choices_come_from_the_registries():
    from grasspixel.color.correction import CORRECTION_METHODS
    from grasspixel.measure.measurement import ESTIMATORS
    from grasspixel.render.quality import QUALITY_PRESETS

    commands = _subparsers()
    for name in ("calibrate", "render", "sweep"):
        assert tuple(_options(commands[name])["--quality"].choices) == tuple(QUALITY_PRESETS), name
    assert tuple(_options(commands["calibrate"])["--correction"].choices) == tuple(CORRECTION_METHODS)
    assert tuple(_options(commands["sweep"])["--estimator"].choices) == tuple(ESTIMATORS)


def test_help_text_has_no_restructuredtext(capsys):
    for name in _subparsers():
        with pytest.raises(SystemExit):
            main([name, "--help"])
        text = capsys.readouterr().out
        assert "``" not in text and not re.search(r":[a-z]+:`", text), (name, text)


@pytest.mark.parametrize("argv, prefix, fragment", [
    (["sweep", "--quality", "best", "--out", "x"], "grasspixel sweep", "invalid choice: 'best'"),
    (["calibrate", "--correction", "magic"], "grasspixel calibrate", "invalid choice: 'magic'"),
    (["map", "lab.csv", "--no-such-option"], "grasspixel", "unrecognized arguments: --no-such-option"),
    (["map"], "grasspixel map", "the following arguments are required: LAB.csv"),
    (["render", "-q", "-v", "--out", "x"], "grasspixel render", "not allowed with argument"),
])
def test_a_usage_error_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, prefix, fragment):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prefix}: error: ") and fragment in err[0], err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flags, level, no_progress", [
    ([], logging.WARNING, False), (["-v"], logging.INFO, False), (["-vv"], logging.DEBUG, False),
    (["-q"], logging.ERROR, True), (["--no-progress"], logging.WARNING, True),
])
def test_quiet_and_verbose_set_the_log_level(monkeypatch, flags, level, no_progress):
    from grasspixel.commands._options import configure_logging

    seen = {}
    args = build_parser().parse_args(["report", "somewhere", *flags])
    monkeypatch.setattr(args, "func", lambda a: seen.update(no_progress=a.no_progress))
    configure_logging(args)
    assert logging.getLogger("grasspixel").level == level
    assert args.no_progress is no_progress
    logging.getLogger("grasspixel").setLevel(logging.NOTSET)


def test_a_warning_reaches_stderr_unless_quiet(capsys):
    from grasspixel.commands._options import configure_logging

    logger = logging.getLogger("grasspixel.test")
    for flags, shown in (([], True), (["-q"], False)):
        configure_logging(build_parser().parse_args(["map", "x.csv", *flags]))
        logger.warning("a test warning")
        assert ("grasspixel: WARNING: a test warning" in capsys.readouterr().err) is shown
    logging.getLogger("grasspixel").setLevel(logging.NOTSET)


def test_engine_and_estimator_choices_come_from_their_registries():
    from grasspixel.measure.measurement import ESTIMATORS
    from grasspixel.render.service import ENGINES

    commands = _subparsers()
    for name in ("render", "sweep", "calibrate", "run", "demo"):
        assert tuple(_options(commands[name])["--engine"].choices) == tuple(ENGINES), name
    assert tuple(_options(commands["sweep"])["--estimator"].choices) == tuple(ESTIMATORS)


#: Options renamed to carry their unit (issue 25), old name -> new name, by command.
RENAMED = {"sweep": {"--lengths": "--lengths-mm"}, "calibrate": {"--lengths": "--lengths-mm"},
           "map": {"--tolerance": "--tolerance-de00"}, "compare": {"--tolerance": "--tolerance-de00"},
           "lut": {"--tolerance": "--tolerance-de00"}, "render": {"--exposure": "--exposure-stops"},
           "measure": {"--thumbnail-width": "--thumbnail-width-px"}}


def test_renamed_options_keep_their_old_name_hidden_and_it_warns_once(capsys):
    from grasspixel.commands._options import _DeprecatedName

    commands = _subparsers()
    for command, names in RENAMED.items():
        options = _options(commands[command])
        for old, new in names.items():
            assert options[old].dest == options[new].dest and options[old].help == argparse.SUPPRESS, (command, old)
            assert old not in commands[command].format_help().replace(new, ""), (command, old)
    _DeprecatedName.warned.discard("--lengths")
    logging.getLogger("grasspixel").setLevel(logging.WARNING)
    from grasspixel.commands._options import configure_logging

    configure_logging(build_parser().parse_args(["map", "x.csv"]))
    for _ in range(2):
        args = build_parser().parse_args(["sweep", "--lengths", "0,7.5", "--out", "x"])
        assert args.lengths_mm == "0,7.5"
    err = capsys.readouterr().err
    assert err.count("--lengths is deprecated; use --lengths-mm") == 1, err
    logging.getLogger("grasspixel").setLevel(logging.NOTSET)


def test_every_option_of_a_physical_quantity_names_its_unit():
    # the options whose values have a unit; a new one without its unit in the name fails here
    unitless_ok = {"--spp", "--seed", "--max-depth", "--levels", "--max-levels", "--bits", "--workers", "--crop-size",
                   "--quality", "--model", "--engine", "--estimator", "--crop", "--correction", "--method",
                   "--variation-seed", "--picture-spp"}
    with_unit = re.compile(r"-(mm|m|deg|px|s|de00|stops)$")
    for name, parser in _subparsers().items():
        for action in parser._actions:
            if action.help == argparse.SUPPRESS or action.type not in (int, float):
                continue
            option = max(action.option_strings, key=len)
            assert option in unitless_ok or with_unit.search(option) or option.startswith("--seconds-"), (name, option)
