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
    (["sweep", "--lengths", "0", "--out", "afile"], "--out 'afile': is a file", ONE_LINE),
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
    (["sweep", "--lengths", "0", "--distance-m", "2", "--angle-deg", "30", "--chart", "chart_bad.csv",
      "--out", "out"], "2 patch(es) are not a plausible chart measurement", 3),
    (["calibrate", "--measurements", "lab.csv", "--chart", "chart_bad.csv", "--environment", "iso3664",
      "--out", "out"], "row 2, patch A1", 3),
    # point 5: runaway inputs and file encodings
    (["render", "--spp", "20000000", "--out", "out"], "--spp: 20000000 is not allowed; expected an integer >= 1 and <= 1.67772e+07", ONE_LINE),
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
    (["sweep", "--lengths", "0:15:0.7", "--out", "out"], "step 0.7 does not divide 15 - 0 = 15 mm (the last length would be 14.7, not 15)", ONE_LINE),
    (["sweep", "--lengths", "0,99", "--out", "out"], "--lengths: 99.0 is not allowed; expected a number >= 0 and <= 15 (mm)", ONE_LINE),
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
