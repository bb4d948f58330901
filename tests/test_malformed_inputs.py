"""Every malformed input of issue 12, as a table: exit code 2, one line, no traceback, no files.

Each row is a command line run in-process (``grasspixel.cli.main``) in a folder holding the
fixtures below; the folder's contents must be the same afterwards (nothing written, nothing
created), and stderr must be one ``grasspixel CMD: error: ...`` line naming the input. Reference
charts with bad patches are the one exception to "one line": a header line and one line per bad
patch.
"""

from __future__ import annotations

import codecs

import numpy as np
import pytest

from grasspixel.cli import main


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A working folder with good and bad input files; the cache defaults into it."""
    from grasspixel.color import get_chart
    from grasspixel.tables import ChartMeasurement, LabSeries, write_chart_table, write_lab_table

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GRASSPIXEL_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "d.ply").mkdir()
    chart = get_chart("spydercheckr24")
    good = ChartMeasurement("iso3664", 2.0, 30.0, chart.patch_ids, chart.reflectance_acescg)
    write_chart_table(tmp_path / "chart.csv", [good])
    bad = chart.reflectance_acescg.copy()
    bad[0, 0], bad[3] = 1e6, 0.0
    write_chart_table(tmp_path / "chart_bad.csv", [ChartMeasurement("iso3664", 2.0, 30.0, chart.patch_ids, bad)])
    lengths = np.arange(0.0, 15.01, 1.5)
    labs = np.column_stack([np.linspace(60, 45, 11), np.linspace(2, -12, 11), np.linspace(45, 30, 11)])
    write_lab_table(tmp_path / "lab.csv", [LabSeries("iso3664", 2.0, 30.0, lengths, labs)])
    (tmp_path / "lab99.csv").write_text("environment,distance_m,angle_deg,length_mm,L,a,b\n"
                                        "room,3,0,0,60,1,45\nroom,3,0,7.5,52,-8,40\nroom,3,0,99,40,-20,30\n")
    good_toml = ('[[environments]]\npreset = "iso3664"\n[viewpoints]\ndistances_m = [3.0]\nangles_deg = [0]\n'
                 '[lengths]\nstart_mm = 0.0\nstop_mm = 15.0\nstep_mm = 7.5\n[mapping]\nlevels = 3\n')
    (tmp_path / "good.toml").write_text(good_toml)
    (tmp_path / "empty.toml").write_text("")
    (tmp_path / "latin1.toml").write_bytes('[experiment]\nname = "caf\u00e9"\n'.encode("latin-1"))
    (tmp_path / "utf16.toml").write_bytes(good_toml.encode("utf-16"))
    (tmp_path / "photo.toml").write_bytes(b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01")
    (tmp_path / "bom.toml").write_bytes(codecs.BOM_UTF8 + b'[experiment]\nname = "x"\n')
    return tmp_path


def _tree(root):
    return sorted((str(p.relative_to(root)), p.is_dir(), p.stat().st_size if p.is_file() else 0)
                  for p in root.rglob("*"))


ONE_LINE = 1
# (argv, fragment of the message, number of lines)
CASES = [
    # point 2: output and cache locations, before any work
    (["render", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["render", "--out", "afile/sub"], "is below 'afile', which is a file", ONE_LINE),
    (["sweep", "--lengths-mm", "0", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart.csv", "--environment", "iso3664",
      "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart.csv", "--environment", "iso3664",
      "--out", "out", "--cache", "afile"], "--cache 'afile': is a file", ONE_LINE),
    (["measure", "session.toml", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["export-mesh", "--length-mm", "1", "--out", "afile/x.ply"], "is below 'afile'", ONE_LINE),
    (["export-mesh", "--length-mm", "1", "--out", "d.ply"], "is a folder; expected a file name", ONE_LINE),
    (["run", "good.toml", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["run", "good.toml", "--cache", "afile"], "--cache 'afile': is a file", ONE_LINE),
    (["demo", "--quick", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["demo", "--quick", "--cache", "afile"], "--cache 'afile': is a file", ONE_LINE),
    (["map", "lab.csv", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["compare", "lab.csv", "lab.csv", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
    (["render", "--out", "/proc/grasspixel-out"], "cannot be written", ONE_LINE),
    # point 3: reference charts
    (["sweep", "--lengths-mm", "0", "--distance-m", "2", "--angle-deg", "30", "--chart", "chart_bad.csv",
      "--out", "out"], "2 patch(es) are not a plausible chart measurement", 3),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart_bad.csv", "--environment", "iso3664",
      "--out", "out"], "row 2, patch A1", 3),
    # point 5: runaway inputs and file encodings
    (["render", "--spp", "20000000", "--out", "out"], "--spp: 20000000 is not allowed; expected an integer >= 1 and <= 16777216", ONE_LINE),
    (["map", "lab.csv", "--levels", "10000", "--out", "out"], "--levels: 10000 is not allowed; expected a whole number from 2 to 11", ONE_LINE),
    (["run", "latin1.toml"], "is not UTF-8 (byte 0xe9", ONE_LINE),
    (["run", "utf16.toml"], "is UTF-16 or UTF-32 encoded", ONE_LINE),
    (["run", "photo.toml"], "is a binary file", ONE_LINE),
    # point 6: nothing to render is an error, not the paper's whole run
    (["run", "empty.toml"], "environments: missing", ONE_LINE),
    (["run", "bom.toml"], "environments: missing", ONE_LINE),  # the BOM itself is accepted
    # point 7: one rule per quantity
    (["render", "--angle-deg", "400", "--out", "out"], "--angle-deg: 400.0 is not allowed; expected a number >= -360 and <= 360 (deg)", ONE_LINE),
    (["render", "--angle-deg", "1e300", "--out", "out"], "--angle-deg: 1e+300 is not allowed", ONE_LINE),
    (["render", "--distance-m", "0", "--out", "out"], "--distance-m: 0.0 is not allowed; expected a number > 0 and <= 100 (m)", ONE_LINE),
    (["render", "--length-mm", "16", "--out", "out"], "--length-mm: 16.0 is not allowed; expected a number >= 0 and <= 15 (mm)", ONE_LINE),
    (["render", "--seed", "-1", "--out", "out"], "--seed: -1 is not allowed", ONE_LINE),
    (["export-mesh", "--length-mm", "99", "--out", "x.ply"], "--length-mm: 99.0 is not allowed", ONE_LINE),
    (["sweep", "--lengths-mm", "0:15:0.7", "--out", "out"], "step 0.7 does not divide 15 - 0 = 15 mm (the last length would be 14.7, not 15)", ONE_LINE),
    (["sweep", "--lengths-mm", "0,99", "--out", "out"], "--lengths-mm: 99.0 is not allowed; expected a number >= 0 and <= 15 (mm)", ONE_LINE),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart.csv", "--environment", "iso3664",
      "--viewpoint", "2,400", "--out", "out"], "--viewpoint angle: 400.0 is not allowed", ONE_LINE),
    (["map", "lab99.csv", "--out", "out"], "column length_mm: 99 is out of range; expected a number >= 0 and <= 15 (mm)", ONE_LINE),
]


@pytest.mark.parametrize("argv, fragment, lines", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_malformed_input_is_one_line_exit_2_and_writes_nothing(folder, capsys, argv, fragment, lines):
    before = _tree(folder)
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.rstrip("\n").splitlines()
    assert len(err) == lines, captured.err
    assert err[0].startswith(f"grasspixel {argv[0]}: error: "), err[0]
    assert fragment in captured.err, captured.err
    assert "Traceback" not in captured.err + captured.out
    assert _tree(folder) == before


# --------------------------------------------------------------------------- issue 25: the last unsafe inputs


def _cores_plus_one() -> str:
    from grasspixel.experiment.distributed import available_cores

    return str(available_cores() + 1)


def _free_port() -> int:
    import socket

    with socket.socket() as probe:  # a port nothing listens on once this closes
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


CROP_TOML = ('[[environments]]\npreset = "iso3664"\n[viewpoints]\ndistances_m = [3.0]\nangles_deg = [0]\n'
             '[lengths]\nstart_mm = 0.0\nstop_mm = 15.0\nstep_mm = 7.5\n[mapping]\nlevels = 3\n'
             '[measurement]\ncrop_size = 1e-9\n')

SPP_TOML = ('[[environments]]\npreset = "iso3664"\n[viewpoints]\ndistances_m = [3.0]\nangles_deg = [0]\n'
            '[lengths]\nstart_mm = 0.0\nstop_mm = 15.0\nstep_mm = 7.5\n[mapping]\nlevels = 3\n'
            '[materials]\nmodel = "thin"\n[quality]\npreset = "draft"\nspp = 2000000\n')

ISSUE_25_CASES = [
    (["sweep", "--lengths-mm", "0", "--cache", "afile", "--out", "out"], "--cache 'afile': is a file"),
    (["run", "good.toml", "--workers", _cores_plus_one()], f"--workers: {_cores_plus_one()} is more than this machine's"),
    (["demo", "--quick", "--workers", _cores_plus_one()], f"--workers: {_cores_plus_one()} is more than this machine's"),
    (["sweep", "--lengths-mm", "0", "--spp", str(2**24 + 1), "--out", "out"], "expected an integer >= 1 and <= 16777216"),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart.csv", "--environment", "iso3664",
      "--spp", str(2**24 + 1), "--out", "out"], "expected an integer >= 1 and <= 16777216"),
    (["run", "crop.toml"], "measurement.crop_size: 1e-09 is not allowed; expected a number >= 0.1 and <= 1"),
    (["sweep", "--lengths-mm", "0", "--crop-size", "1e-9", "--out", "out"], "--crop-size: 1e-09 must be a fraction in [0.1, 1]"),
    (["demo", "--scheduler", "tcp://127.0.0.1"], "scheduler"),  # replaced by a free port below
    # a plan above the limit asks for --yes and says its estimate (issue 25: --spp 2000000 ran for 31 h)
    (["sweep", "--lengths-mm", "0", "--spp", "2000000", "--out", "out"], "give --yes to start it"),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart.csv", "--environment", "iso3664",
      "--spp", "2000000", "--out", "out"], "give --yes to start it"),
    (["run", "spp.toml"], "give --yes to start it"),
    (["sensitivity", "spp.toml", "--out", "out"], "give --yes to start it"),
]


@pytest.mark.parametrize("argv, fragment", ISSUE_25_CASES, ids=[" ".join(c[0])[:60] for c in ISSUE_25_CASES])
def test_issue_25_unsafe_input_is_one_line_exit_2_and_writes_nothing(folder, capsys, argv, fragment):
    (folder / "crop.toml").write_text(CROP_TOML)
    (folder / "spp.toml").write_text(SPP_TOML)
    if "--scheduler" in argv:
        port = _free_port()
        argv = [*argv[:-1], f"tcp://127.0.0.1:{port}"]
        fragment = f"--scheduler: no Dask scheduler answered at tcp://127.0.0.1:{port}"
    before = _tree(folder)
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.rstrip("\n").splitlines()
    assert len(err) == 1 and err[0].startswith(f"grasspixel {argv[0]}: error: "), captured.err
    assert fragment in captured.err, captured.err
    assert _tree(folder) == before


def test_the_spp_limit_is_the_render_stages_max_spp():
    from grasspixel.render.engine import MAX_SPP
    from grasspixel.validation import RULES

    assert RULES["spp"].high == MAX_SPP


def test_report_refuses_a_link_out_of_its_folder_before_reading(tmp_path, capsys):
    results, elsewhere = tmp_path / "results", tmp_path / "elsewhere"
    results.mkdir()
    elsewhere.mkdir()
    (results / "figures").symlink_to(elsewhere, target_is_directory=True)
    assert main(["report", str(results)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grasspixel report: error: DIR ") and "figures is a symbolic link" in err[0]
    assert list(elsewhere.iterdir()) == []


def test_no_writer_follows_a_link_out_of_a_confined_folder(tmp_path):
    from grasspixel.errors import InputError
    from grasspixel.fileio import confined_to, write_json, write_text

    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    (out / "a").mkdir(parents=True)
    elsewhere.mkdir()
    (out / "a" / "b").symlink_to(elsewhere, target_is_directory=True)
    (out / "inside").symlink_to(out / "a", target_is_directory=True)  # a link that stays inside is fine
    (elsewhere / "x.json").write_text("{}")
    (out / "file.json").symlink_to(elsewhere / "x.json")
    with confined_to(out, "DIR"):
        for path in (out / "a" / "b" / "fig.png", out / "a" / "b" / "new" / "deeper.txt"):
            with pytest.raises(InputError, match="would be written through a symbolic link"):
                write_text(path, "x")
        write_json(out / "file.json", {"a": 1})  # replaces the link itself: nothing outside changes
        write_text(out / "inside" / "ok.txt", "fine")
    assert sorted(p.name for p in elsewhere.iterdir()) == ["x.json"] and (elsewhere / "x.json").read_text() == "{}"
    assert (out / "a" / "ok.txt").read_text() == "fine" and not (out / "file.json").is_symlink()
    write_text(out / "a" / "b" / "free.txt", "outside a confined block, links are the user's business")
    assert (elsewhere / "free.txt").is_file()


class _Planted:
    """Unpickling this creates the file ``path`` (what an attacker's job file could do)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_the_spectral_reference_child_never_unpickles_a_file(tmp_path):
    import os
    import pickle
    import subprocess
    import sys
    from pathlib import Path

    marker = tmp_path / "owned"
    job = tmp_path / "job.pickle"
    job.write_bytes(pickle.dumps(_Planted(str(marker))))
    src = str(Path(__file__).resolve().parents[1] / "src")
    result = subprocess.run([sys.executable, "-m", "grasspixel.reference.photograph", str(job)], input=b"",
                            capture_output=True, env={**os.environ, "PYTHONPATH": src}, timeout=120)
    assert result.returncode == 2 and b"the job on stdin" in result.stderr
    assert not marker.exists()


def test_the_spectral_reference_sends_its_job_on_stdin_and_writes_no_job_file(tmp_path, monkeypatch):
    import pickle
    import subprocess

    from grasspixel.reference import photograph

    seen = {}

    class FakeChild:
        def __init__(self, argv, **kwargs):
            import io

            seen["argv"] = argv
            self.stdin = io.TextIOWrapper(io.BytesIO())
            self.stdin.close = lambda: seen.setdefault("job", pickle.loads(self.stdin.buffer.getvalue()))
            self.stdout, self.stderr = iter(["done\n"]), io.StringIO("")
            self.returncode = 0

        def wait(self):
            return 0

    monkeypatch.setattr(subprocess, "Popen", FakeChild)
    job = {"out_dir": str(tmp_path), "anything": [1, 2]}
    photograph._photograph_in_child(job, None)
    assert seen["argv"][-2:] == ["grasspixel.reference.photograph", "-"] and seen["job"] == job
    assert list(tmp_path.iterdir()) == []


SESSION_HEAD = """[session]
chart = "colorchecker-classic"
[[viewpoint]]
environment = "daylight"
distance_m = 0.6
angle_deg = 0
crop = [560, 620, 700, 700]
chart_corners = [[237.5, 281.0], [531.0, 281.5], [536.5, 465.5], [237.0, 475.0]]
"""


@pytest.mark.parametrize("pattern", ["len_{length_mm.__class__}.jpg", "len_{length_mm[0]}.jpg", "len_{0}.jpg",
                                     "len_{length_mm!r}.jpg", "len_{length_mm:{width}}.jpg", "len_{}.jpg",
                                     "len_{length_mm.real:05.2f}.jpg"])
def test_the_photo_name_pattern_takes_only_the_plain_field(tmp_path, capsys, pattern):
    (tmp_path / "s.toml").write_text(SESSION_HEAD + f'photos = "{pattern}"\nlengths_mm = [0, 15]\n')
    assert main(["measure", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "viewpoint[0].photos" in err[0] and "only field is {length_mm}" in err[0], err
    assert not (tmp_path / "out").exists()


def test_the_photo_name_pattern_accepts_format_specs(tmp_path):
    from grasspixel.fileio import read_toml
    from grasspixel.photos.session import parse_session

    (tmp_path / "s.toml").write_text(SESSION_HEAD + 'photos = "d/{length_mm:05.2f}_{{raw}}_{length_mm:g}.jpg"\n'
                                                    "lengths_mm = [0, 7.5]\n")
    session = parse_session(read_toml(tmp_path / "s.toml", "photo session file"), tmp_path, check_files=False)
    assert [p.path.name for p in session.viewpoints[0].photos] == ["00.00_{raw}_0.jpg", "07.50_{raw}_7.5.jpg"]


def test_photos_of_one_viewpoint_in_different_sizes_are_an_error_and_nothing_is_written(tmp_path, capsys):
    import shutil
    from pathlib import Path

    import imageio.v3 as iio

    photo = Path(__file__).parent / "data" / "colorchecker-classic-daylight.jpg"
    shutil.copy(photo, tmp_path / "a.jpg")
    image = iio.imread(photo)
    iio.imwrite(tmp_path / "b.png", np.pad(image, ((0, 8), (0, 16), (0, 0)), mode="edge"))  # 16 px wider, 8 taller
    (tmp_path / "s.toml").write_text(SESSION_HEAD + '[[viewpoint.photo]]\nlength_mm = 0\nfile = "a.jpg"\n'
                                                    '[[viewpoint.photo]]\nlength_mm = 15\nfile = "b.png"\n')
    out = tmp_path / "out"
    assert main(["measure", str(tmp_path / "s.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    height, width = image.shape[:2]
    assert len(err) == 1 and f"b.png is {width + 16} x {height + 8} px, but" in err[0], err
    assert f"a.jpg is {width} x {height} px; every photo of a viewpoint must have the same size" in err[0]
    assert not out.exists()


def test_viewpoints_may_have_photos_of_different_sizes(tmp_path):
    import shutil
    from pathlib import Path

    import imageio.v3 as iio

    from grasspixel.photos.session import load_session, measure_session

    photo = Path(__file__).parent / "data" / "colorchecker-classic-daylight.jpg"
    shutil.copy(photo, tmp_path / "a.jpg")
    iio.imwrite(tmp_path / "b.png", np.pad(iio.imread(photo), ((0, 8), (0, 16), (0, 0)), mode="edge"))
    second = SESSION_HEAD.replace("[session]\nchart = \"colorchecker-classic\"\n", "").replace("0.6", "1.2")
    (tmp_path / "s.toml").write_text(SESSION_HEAD + '[[viewpoint.photo]]\nlength_mm = 0\nfile = "a.jpg"\n'
                                     + second + '[[viewpoint.photo]]\nlength_mm = 0\nfile = "b.png"\n')
    measurement = measure_session(load_session(tmp_path / "s.toml"))
    assert [v.spec.viewpoint.distance_m for v in measurement.viewpoints] == [0.6, 1.2]


def test_a_plan_above_the_limit_says_its_estimate_and_yes_lets_it_through(folder):
    from grasspixel.cli import build_parser
    from grasspixel.errors import InputError
    from grasspixel.experiment.plan import PLAN_LIMIT_S, RunPlan, check_plan_limit

    over = RunPlan(1, 3, 40, 0, PLAN_LIMIT_S * 1.5, False)
    with pytest.raises(InputError, match=r"about 40 renders, about 3.0 h, more than the 2 h"):
        check_plan_limit(over, yes=False)
    check_plan_limit(over, yes=True)
    check_plan_limit(RunPlan(1, 3, 40, 0, PLAN_LIMIT_S, False), yes=False)  # at the limit: runs
    for command in ("run", "demo", "sweep", "calibrate", "sensitivity"):
        action = next(a for a in build_parser()._subparsers._group_actions[0].choices[command]._actions
                      if "--yes" in a.option_strings)
        assert action.default is False, command
