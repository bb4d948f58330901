"""What a run leaves and says at the end (issue 25): the manifest's provenance, the zero-padded file
names and the closing summary per viewpoint, on the closed-form chain of tests/test_experiment_chain.py."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys

import pytest
from rich.console import Console

from grasspixel.commands.run import print_summary
from grasspixel.experiment.results import MANIFEST_SCHEMA_VERSION, source_commit
from grasspixel.tables import closeup_stem, image_stem
from test_experiment_chain import AnalyticChain, _config, analytic_reference


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    out = root / "out"
    summary = AnalyticChain(_config(root), reference=analytic_reference).run(
        out_dir=out, cache_dir=root / "cache", progress=False, report=False)
    return out, summary


def test_the_manifest_says_where_how_and_in_what_colours_it_was_made(run):
    out, _ = run
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["schema_version"] == MANIFEST_SCHEMA_VERSION == 1
    assert manifest["command_line"] == shlex.join(sys.argv) and manifest["working_directory"] == os.getcwd()
    assert manifest["host"]["cpu_count"] == os.cpu_count() and 1 <= manifest["host"]["cores_available"] <= os.cpu_count()
    basis = manifest["color_basis"]
    assert basis["rgb"].startswith("ACEScg") and basis["lab_white"] == "D50" and basis["observer"] == "CIE 1931 2 deg"
    assert manifest["git"] == source_commit()
    # the reference used: its kind, the [synthetic_reference] keys it reads and those it ignores
    reference = manifest["reference"]
    assert reference["kind"] == "rgb" and "synthetic_reference.yellow" in reference["keys_used"]
    assert "synthetic_reference.spp" in reference["keys_ignored"]
    for key in ("experiment", "versions", "seeds", "renders", "cache_hits", "synthetic_reference_settings"):
        assert key in manifest  # the keys before issue 25 are kept


def test_the_git_commit_is_that_of_the_packages_checkout_or_none(tmp_path):
    import grasspixel

    package = os.path.dirname(grasspixel.__file__)
    try:
        head = subprocess.run(["git", "-C", package, "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        head = None
    found = source_commit()
    assert (found and found["commit"]) == head or (found is None and head is None)
    assert source_commit(tmp_path) is None  # not a checkout
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "__init__.py").write_text("")
    assert source_commit(tmp_path) is None  # a checkout that does not track the package's files


def test_images_are_named_to_sort_as_their_numbers(run):
    out, _ = run
    names = sorted(p.stem for p in (out / "images").glob("*.exr"))
    assert names and all(re.fullmatch(r"iso3664_d\d\d\.\d\d_t\d\d\.\d\d_L\d\d\.\d\d", n) for n in names)
    lengths = [float(n.rsplit("_L", 1)[1]) for n in names if n.startswith(image_stem("iso3664", 1.0, 0.0, 0)[:-7])]
    assert lengths == sorted(lengths) and len(lengths) == 5
    assert sorted([closeup_stem(v) for v in (15.0, 7.5, 0.0, 10.0)]) == [closeup_stem(v) for v in (0.0, 7.5, 10.0, 15.0)]


def test_the_closing_summary_gives_each_viewpoint_with_units_and_feasibility(run):
    out, summary = run
    mappings = {(m["environment"], m["distance_m"], m["angle_deg"], m["source"]): m
                for m in json.loads((out / "mapping.json").read_text())["mappings"]}
    assert len(summary.viewpoints) == 2
    for row in summary.viewpoints:
        cg = mappings[(row["environment"], row["distance_m"], row["angle_deg"], "cg")]
        real = mappings[(row["environment"], row["distance_m"], row["angle_deg"], "real")]
        assert row["feasible"] == cg["feasible"] and row["reference_feasible"] == real["feasible"]
        assert row["delta_e_ends"] == pytest.approx(cg["delta_e_ends"], abs=1e-12)
        assert row["chosen_lengths_mm"] == [d["best_length_mm"] for d in cg["levels_detail"]]
    console = Console(record=True, width=200, file=open(os.devnull, "w"))
    print_summary(summary, console)
    lines = console.export_text().splitlines()
    for row in summary.viewpoints:
        line = next(li for li in lines if li.startswith(f"iso3664 {row['distance_m']:g} m 0 deg: "))
        assert f"dE00(0, 15 mm) {row['delta_e_ends']:.1f}, " in line
        assert ("not feasible" if not row["feasible"] else ", feasible,") in line
        levels = " / ".join("-" if v is None else f"{v:g}" for v in row["chosen_lengths_mm"])
        assert f"levels {levels} mm" in line


def test_the_manifests_versions_import_no_renderer():
    """Importing Mitsuba before the render stage sets up Dr.Jit's LLVM leaves a process with
    scalar_rgb only: a chain that renders nothing once did so by writing its manifest."""
    import subprocess
    import sys

    code = ("import sys; from grasspixel.experiment.results import _versions; v = _versions(); "
            "print(sorted(n for n in ('mitsuba', 'drjit', 'bpy') if n in sys.modules), 'mitsuba' in v)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["[]", "True"], done.stdout + done.stderr
