"""The length sweep and its argument parsing."""

from __future__ import annotations

import pytest

from grasspixel.errors import InputError
from grasspixel.measure.measurement import DEFAULT_LENGTHS_MM
from grasspixel.measure.sweep import parse_rgb
from grasspixel.validation import read_lengths_mm


def parse_lengths(text, max_length_mm=None):
    return read_lengths_mm(text, "--lengths", max_length_mm=max_length_mm)


def test_default_lengths_are_the_papers():
    assert len(DEFAULT_LENGTHS_MM) == 21 and DEFAULT_LENGTHS_MM[0] == 0.0 and DEFAULT_LENGTHS_MM[-1] == 15.0
    assert parse_lengths("0:15:0.75") == DEFAULT_LENGTHS_MM
    assert parse_lengths("0:15:5") == (0.0, 5.0, 10.0, 15.0)
    assert parse_lengths("7.5") == (7.5,)


@pytest.mark.parametrize("text", ["0:15", "0:15:0", "15:0:1", "a,b", "0;15", "", "0:15:-1", "-1,3", "0,16", "0,0"])
def test_malformed_lengths(text):
    with pytest.raises(InputError, match="--lengths"):
        parse_lengths(text, max_length_mm=15.0)


@pytest.mark.parametrize("text", ["1,1", "1,1,0,0", "2.5,1,0", "-0.1,1,0", "nan,1,0", "r,g,b"])
def test_bad_colors(text):
    with pytest.raises(InputError, match="--green"):
        parse_rgb(text, "--green")


def test_sweep_settings_come_as_an_object_or_as_its_fields_never_both():
    """The keywords build the settings (they were once ignored silently next to ``settings=``)."""
    from grasspixel.calibrate import MitsubaSimulator
    from grasspixel.measure.measurement import MeasurementSettings, split_settings
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import Viewpoint

    settings, rest = split_settings(None, {"spp": 8, "seed": 3, "estimator": "per-pixel", "camera": None})
    assert settings == MeasurementSettings(spp=8, seed=3, estimator="per-pixel") and rest == {"camera": None}
    given = MeasurementSettings(spp=4)
    assert split_settings(given, {"camera": None}) == (given, {"camera": None})
    with pytest.raises(InputError, match=r"settings: give a MeasurementSettings or its fields \(seed, spp\), not both"):
        sweep("iso3664", Viewpoint(1.0, 0.0), (0.0,), settings=given, spp=8, seed=1)
    with pytest.raises(InputError, match=r"settings: .*\(seed\), not both"):
        MitsubaSimulator("iso3664", 1.0, 0.0, settings=given, seed=1)


def _cli(argv):
    from grasspixel.cli import main

    return main(argv)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--lengths-mm", "0:15"], "--lengths-mm"),
        (["--lengths-mm", "0,20"], "--lengths-mm"),
        (["--green", "2.5,1,0"], "--green"),
        (["--yellow", "1,1"], "--yellow"),
        (["--distance-m", "-1"], "--distance-m"),
        (["--quality", "best"], "quality"),
        (["--spp", "0"], "--spp"),
    ],
)
def test_sweep_bad_arguments_exit_2_and_write_nothing(tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    assert _cli(["sweep", "--environment", "iso3664", "--distance-m", "3", "--angle-deg", "0", *extra,
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not out.exists()


def test_render_bad_arguments_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert _cli(["render", "--length-mm", "16", "--out", str(out)]) == 2
    assert _cli(["render", "--windows", "sky", "--out", str(out)]) == 2
    assert _cli(["render", "--environment", str(tmp_path / "missing.exr"), "--out", str(out)]) == 2
    assert not out.exists()
    assert all(len(line) > 0 for line in capsys.readouterr().err.strip().splitlines())


def test_sweep_command_on_a_tiny_case_writes_tables_read_back(mitsuba, tmp_path):
    import numpy as np

    from grasspixel.color import get_chart
    from grasspixel.tables import ChartMeasurement, read_chart_table, read_lab_table, write_chart_table

    out = tmp_path / "sweep"
    args = ["sweep", "--environment", "iso3664", "--distance-m", "3", "--angle-deg", "60",
            "--lengths-mm", "0:15:7.5", "--spp", "3", "--seed", "4", "--no-progress", "--cache", str(tmp_path / "c")]
    assert _cli([*args, "--out", str(out)]) == 0
    (series,) = read_lab_table(out / "lab.csv")
    assert series.environment == "iso3664" and series.distance_m == 3.0 and series.angle_deg == 60.0
    assert series.lengths_mm.tolist() == [0.0, 7.5, 15.0] and np.all(np.isfinite(series.labs))
    (chart,) = read_chart_table(out / "chart.csv")
    assert chart.patch_ids == tuple(get_chart("spydercheckr24").patch_ids) and np.all(chart.rgb > 0)
    assert sorted(p.name for p in (out / "windows").glob("pixel_*.exr")) == [
        "pixel_00.00mm.exr", "pixel_07.50mm.exr", "pixel_15.00mm.exr"]
    # a reference chart table equal to the datasheet gives the same Lab as the default target
    reference = tmp_path / "reference.csv"
    datasheet = get_chart("spydercheckr24")
    write_chart_table(reference, [ChartMeasurement("iso3664", 3.0, 60.0, datasheet.patch_ids,
                                                   datasheet.reflectance_acescg)])
    again = tmp_path / "again"
    assert _cli([*args, "--chart", str(reference), "--out", str(again)]) == 0
    (series2,) = read_lab_table(again / "lab.csv")
    assert np.allclose(series2.labs, series.labs, atol=1e-9)


def test_render_command_writes_exr_tiff_png(mitsuba, tmp_path):
    import json

    import numpy as np

    from grasspixel.render.output import read_exr, read_tiff16

    out = tmp_path / "view"
    assert _cli(["render", "--environment", "iso3664", "--distance-m", "3", "--angle-deg", "30",
                 "--length-mm", "7.5", "--windows", "pixel", "--spp", "1", "--out", str(out)]) == 0
    manifest = json.loads((out / "render.json").read_text())
    (record,) = manifest["images"]
    x0, y0, x1, y1 = record["window_px"]
    exr = read_exr(out / "pixel.exr")
    assert exr.shape == (y1 - y0, x1 - x0, 3) and exr.dtype == np.float32
    tiff = read_tiff16(out / "pixel.tif")
    scale = manifest["tiff_scale"]["pixel"]
    assert np.max(np.abs(tiff - exr)) <= scale / 65535
    assert (out / "pixel.png").stat().st_size > 0


def test_sweep_chooses_spp_from_a_pilot_measurement(mitsuba):
    from grasspixel.render.quality import Quality
    from grasspixel.measure.parts import CHART_NOISE_FACTOR
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint

    loose = Quality("loose", 2.0, min_spp=1, pilot_spp=2)
    tight = Quality("tight", 0.5, min_spp=1, pilot_spp=2)
    results = [sweep("iso3664", Viewpoint(3.0, 0.0), (0.0, 15.0), materials=GrassMaterials(model="thin"),
                     quality=q, seed=2, chart_image_spp=0) for q in (loose, tight)]
    for result, quality in zip(results, (loose, tight)):
        assert result.noise_constant > 0
        pixels = (result.window_px[0][2] - result.window_px[0][0]) * (result.window_px[0][3] - result.window_px[0][1])
        # the chosen spp meets the target by the measured constant (up to the ceiling)
        assert quality.expected_noise_de00(result.window_px[0], result.spp,
                                           result.noise_constant * CHART_NOISE_FACTOR) <= quality.noise_target_de00
        assert result.spp * pixels >= 1
    # a 4x tighter target costs about 16x the samples (same scene: the pilot measures similar K)
    ratio = results[1].spp / results[0].spp
    assert 4 <= ratio <= 64, (results[0].spp, results[1].spp)


def test_measured_noise_predicts_the_difference_between_two_seeds(mitsuba):
    """Each length's measured noise (from its own two half renders and the chart's two halves) is
    the expected dE00 between sweeps with other seeds: compared with the dE00 actually seen between
    seeds 1 and 2 over 5 lengths (one skewed draw each, hence the wide band)."""
    import numpy as np

    from grasspixel.color import delta_e00
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint

    lengths = (0.0, 3.75, 7.5, 11.25, 15.0)
    runs = [sweep("uniform", Viewpoint(3.0, 0.0), lengths, materials=GrassMaterials(model="thin"), spp=8,
                  seed=s, chart_image_spp=0) for s in (1, 2)]
    for run in runs:
        assert len(run.noise_de00) == len(lengths)
        for row in run.noise_de00:
            assert row["spp"] == 8 and row["window"] > 0 and row["chart"] >= 0
            assert row["total"] == pytest.approx(np.hypot(row["window"], row["chart"]))
    seen = np.mean([float(delta_e00(a, b)) for a, b in zip(runs[0].series.labs, runs[1].series.labs)])
    measured = np.mean([[row["total"] for row in run.noise_de00] for run in runs])
    print(f"mean dE00 between seeds {seen:.3f}, measured noise {measured:.3f}")
    assert 0.4 * measured <= seen <= 2.5 * measured


def test_a_length_above_the_target_is_rendered_again_until_it_meets_it(mitsuba):
    from grasspixel.render.quality import Quality
    from grasspixel.measure.sweep import sweep
    from grasspixel.scene import GrassMaterials, Viewpoint

    # a pilot of 1 spp under-reads nothing here, but a 4x looser model constant (through the
    # explicit spp) leaves the window 4x short of its samples: the top-up has to find that
    target = Quality("t", 0.3, min_spp=1, pilot_spp=2)
    run = sweep("uniform", Viewpoint(3.0, 0.0), (0.0, 15.0), materials=GrassMaterials(model="thin"), spp=2,
                quality=target, seed=4, chart_image_spp=0, top_up=True)
    before = sweep("uniform", Viewpoint(3.0, 0.0), (0.0, 15.0), materials=GrassMaterials(model="thin"), spp=2,
                   quality=target, seed=4, chart_image_spp=0)
    for topped, plain in zip(run.noise_de00, before.noise_de00):
        print(plain, "->", topped)
        if plain["total"] > 1.25 * target.noise_target_de00:
            assert topped["spp"] > plain["spp"]
            assert topped["total"] < plain["total"]
            assert topped["total"] <= 1.6 * target.noise_target_de00
        else:
            assert topped["spp"] == plain["spp"]
    assert any(t["spp"] > p["spp"] for t, p in zip(run.noise_de00, before.noise_de00))
