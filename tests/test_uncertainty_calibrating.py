"""The calibrating study (issue 24): a reference-stage value changes the photographs, hence the
calibrated materials, hence the level lengths.

The chain here is closed form where it can be: the photographs are the analytic pixel
(:class:`grasspixel.calibrate.AnalyticSimulator`) at hidden materials that each camera and white
balance shift by a known amount (the stand-in of :func:`grasspixel.reference.photograph.spectral_reference`,
counted), the twin is the same analytic pixel calibrated to them by the experiment's own
calibrator (:func:`grasspixel.calibrate.calibrate`, the fast method, counted, not replaced), and
the sweep is the analytic pixel at the calibrated materials. So the level lengths a reference value
should give are known: those of the analytic pixel at that reference's hidden materials, to within
the calibration's criterion (dE00 < 1 at D), which is at most one length step here.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.calibrate import CALIBRATION_METHODS, AnalyticSimulator, CalibrationTarget, Evaluator
from grasspixel.color import get_chart
from grasspixel.scene import Viewpoint
from grasspixel.tables import ChartMeasurement, LabSeries
from grasspixel.uncertainty.parameters import Configuration, parameter_range
from grasspixel.uncertainty.simulators import CalibratingSimulator, SweepSimulator
from grasspixel.uncertainty.study import StudySettings, mapping_outputs, study_plan, study_viewpoint

KEY = ("iso3664", 1.0, 0.0)
STEP_MM = 0.75
LENGTHS = tuple(float(v) for v in np.round(np.arange(0.0, 15.0 + STEP_MM / 2, STEP_MM), 6))
CALIBRATION = (0.0, 15.0)
NIKON, CIE = "Nikon 5100 (NPL)", "CIE 1931 2 Degree Standard Observer"
#: The reference's shift, by camera: the hidden materials of its photographs (inside the paper's box).
HIDDEN = {NIKON: ((1.0, 0.8, 0.1), (0.2, 1.1, 0.5)), CIE: ((1.0, 0.8, 0.1), (0.25, 0.6, 0.2))}
#: ... and by white balance: added to the green's blue.
WHITE_BALANCE_GREEN_B = {"paper": 0.0, "spot": 0.25}
SETTINGS = StudySettings(morris_trajectories=2, morris_levels=4, sobol_parameters=0, levels=5)
MORRIS_DELTA = SETTINGS.morris_levels / (2.0 * (SETTINGS.morris_levels - 1))


def hidden(reference) -> tuple[tuple, tuple]:
    yellow, green = HIDDEN[reference.camera]
    return yellow, (green[0], green[1], green[2] + WHITE_BALANCE_GREEN_B[reference.white_balance])


def analytic_pixel(configuration: Configuration) -> AnalyticSimulator:
    """The analytic pixel of a configuration: the twin-stage ``crop_size`` sets its green share at 15 mm."""
    return AnalyticSimulator(green_fraction_range=(0.04, 0.4 + 0.3 * float(configuration.settings.crop_size)))


def chart_measurement() -> ChartMeasurement:
    chart = get_chart("spydercheckr24")
    return ChartMeasurement(*KEY, tuple(chart.patch_ids), np.asarray(chart.reflectance_acescg, float))


def target(labs, lengths) -> CalibrationTarget:
    return CalibrationTarget(LabSeries(*KEY, np.asarray(lengths, float), np.asarray(labs, float)), chart_measurement(),
                             CALIBRATION)


def analytic_labs(pixel: AnalyticSimulator, yellow, green, lengths) -> np.ndarray:
    """The pixel's Lab at each length, measured as the evaluator measures (uncorrected tiff)."""
    placeholder = target(np.tile([50.0, 0.0, 0.0], (len(lengths), 1)), lengths)
    return Evaluator(pixel, placeholder, correction_method=None).labs(yellow, green, lengths)


def baseline() -> Configuration:
    from grasspixel.reference.photograph import ReferenceSettings

    return Configuration.nominal("iso3664", reference=ReferenceSettings())


def expected_outputs(reference) -> np.ndarray:
    """The study's outputs of the real pixel (the baseline's) at this reference's hidden materials."""
    return mapping_outputs(LENGTHS, analytic_labs(analytic_pixel(baseline()), *hidden(reference), LENGTHS))


class AnalyticCalibrating(CalibratingSimulator):
    """The calibrating simulator with the analytic pixel as its evaluator's renderer and its sweep."""

    def __init__(self) -> None:
        super().__init__({KEY: (baseline(), Viewpoint(1.0, 0.0))}, LENGTHS, CALIBRATION, "fast")
        self.seen: list[tuple[float, str, str]] = []
        self.sweep_charts: list[np.ndarray] = []

    def evaluator(self, configuration, key, reference):
        settings = self.reference_settings(configuration)
        self.seen.append((float(configuration.settings.crop_size), settings.camera, settings.white_balance))
        return Evaluator(analytic_pixel(configuration), CalibrationTarget(reference[0], reference[1], CALIBRATION),
                         correction_method=None)

    def sweep_series(self, configuration, key, target_chart_rgb=None):
        self.sweep_charts.append(np.asarray(target_chart_rgb))
        materials = configuration.materials
        return np.array(LENGTHS), analytic_labs(analytic_pixel(configuration), materials.yellow_scattering_color,
                                                materials.green_scattering_color, LENGTHS)


@pytest.fixture
def counted(monkeypatch):
    """The spectral photographs replaced by the analytic pixel at the hidden materials (counted),
    the experiment's fast calibrator wrapped by a counter (it still calibrates)."""
    from grasspixel.reference import photograph

    calls = {"photographs": [], "calibrations": 0}

    def photographs(views, lengths_mm, design, materials, chart="spydercheckr24", settings=None, cache_dir=None,
                    out_dir=None, progress=None, spectra=None, environments=None):
        calls["photographs"].append((views[0].room, settings.camera, settings.white_balance,
                                     tuple(lengths_mm), design, materials))
        labs = analytic_labs(analytic_pixel(baseline()), *hidden(settings), lengths_mm)
        view = views[0]
        return ([LabSeries(view.room, view.distance_m, view.angle_deg, np.asarray(lengths_mm, float), labs)],
                [chart_measurement()], {})

    fast = CALIBRATION_METHODS["fast"]

    def counting(*args, **kwargs):
        calls["calibrations"] += 1
        return fast(*args, **kwargs)

    monkeypatch.setattr(photograph, "spectral_reference", photographs)
    monkeypatch.setitem(CALIBRATION_METHODS, "fast", counting)
    return calls


def test_the_camera_moves_the_levels_by_the_known_shift_of_its_calibrated_twin(counted):
    simulator = AnalyticCalibrating()
    ranges = {"reference_camera": parameter_range("reference_camera"),
              "reference_white_balance": parameter_range("reference_white_balance", levels=["paper"])}
    study = study_viewpoint(simulator, KEY, ranges, SETTINGS)
    from grasspixel.reference.photograph import ReferenceSettings

    nikon, cie = expected_outputs(ReferenceSettings()), expected_outputs(ReferenceSettings(camera=CIE))
    levels = slice(0, SETTINGS.levels - 2)
    shift = np.abs(cie - nikon)[levels]
    assert np.all(shift >= 2 * STEP_MM - 1e-9), shift  # the test's reference shift moves every level
    # a two-level parameter's every Morris step swaps the level: mu* = |shift| / delta, to a step
    mu_star = np.array([study.statistic("morris", "mu_star", "reference_camera", o) for o in study.outputs])[levels]
    np.testing.assert_allclose(mu_star * MORRIS_DELTA, shift, atol=STEP_MM + 1e-9)
    np.testing.assert_allclose(study.nominal[levels], nikon[levels], atol=STEP_MM + 1e-9)
    assert study.statistic("morris", "mu_star", "reference_white_balance", "level_1_mm") == 0.0
    # two distinct references, each photographed once at the calibration lengths, one calibration each
    # (the nominal, white balance given, and a Morris point at Nikon are one configuration)
    assert sorted(c[1] for c in counted["photographs"]) == [CIE, NIKON]
    assert all(c[2] == "paper" and c[3] == CALIBRATION for c in counted["photographs"])
    assert counted["calibrations"] == len(simulator.calibrations) == 2


def test_twin_values_reach_the_calibrated_twin_and_each_reference_is_photographed_once(counted):
    simulator = AnalyticCalibrating()
    ranges = {"reference_camera": parameter_range("reference_camera"),
              "crop_size": parameter_range("crop_size", 0.75, 0.85)}
    study = study_viewpoint(simulator, KEY, ranges, SETTINGS)
    assert study.simulations > 2
    assert sorted(c[1] for c in counted["photographs"]) == [CIE, NIKON]  # by reference_key: once each
    base = baseline()
    for _, _, _, _, design, materials in counted["photographs"]:  # the real pixel is the baseline's
        assert design == base.design and materials == base.materials
    # every calibration saw its sample's crop size (applied before calibrating), one per configuration
    assert counted["calibrations"] == len(simulator.seen) >= study.simulations - 1
    assert len({s[0] for s in simulator.seen}) > 1 and all(0.75 <= s[0] <= 0.85 for s in simulator.seen[1:])
    # the sweep is corrected to the reference chart (the run's sweep step corrects to it)
    reference_chart = np.asarray(chart_measurement().rgb)
    assert all(np.array_equal(chart, reference_chart) for chart in simulator.sweep_charts)


def test_a_reference_parameter_held_at_one_value_has_a_zero_band_at_that_value(counted):
    simulator = AnalyticCalibrating()
    ranges = {"reference_camera": parameter_range("reference_camera", levels=[CIE]),
              "reference_white_balance": parameter_range("reference_white_balance", levels=["spot"])}
    study = study_viewpoint(simulator, KEY, ranges, SETTINGS)
    from grasspixel.reference.photograph import ReferenceSettings

    assert study.band_source == "nominal" and np.array_equal(study.band_low, study.band_high)
    expected = expected_outputs(ReferenceSettings(camera=CIE, white_balance="spot"))
    np.testing.assert_allclose(study.nominal[:-1], expected[:-1], atol=STEP_MM + 1e-9)  # the held value, not Nikon's
    assert [c[1:3] for c in counted["photographs"]] == [(CIE, "spot")]
    assert counted["calibrations"] == 1


def test_the_calibrating_simulator_photographs_with_the_run_s_own_settings(monkeypatch, tmp_path):
    """The run's spectral reference method and the study's simulator hand spectral_reference the same
    settings, design, materials and chart (the experiment's), the study at the calibration lengths."""
    from grasspixel.commands.demo import demo_experiment
    from grasspixel.commands.sensitivity import baselines
    from grasspixel.experiment.config import parse_experiment
    from grasspixel.reference import photograph
    from grasspixel.render.cache import RenderCache

    data = demo_experiment(quick=True)
    data["uncertainty"] = {"parameters": ["reference_camera"]}
    config = parse_experiment(data, tmp_path)
    seen = []

    class Recorded(Exception):
        pass

    def record(job, progress=None, on_view=None):  # where the run's and the study's photographs are made
        seen.append((job.views[0], tuple(job.lengths_mm), job.design, job.materials, job.chart, job.settings))
        raise Recorded

    monkeypatch.setattr(photograph, "photographed_reference", record)
    key = next(iter(baselines(config)))
    run_view = Viewpoint(key[1], key[2], room=key[0])
    base = baselines(config)[key][0]
    with pytest.raises(Recorded):
        photograph.experiment_reference(config, [run_view], {key[0]: base.environment}, base.design,
                                        RenderCache(tmp_path / "cache"), tmp_path / "run")
    simulator = CalibratingSimulator(baselines(config), config.lengths_mm, config.calibration_lengths_mm,
                                     cache=RenderCache(tmp_path / "cache"))
    with pytest.raises(Recorded):
        simulator.lab_series({}, key)
    (run_view_, run_lengths, *run_rest), (study_view, study_lengths, *study_rest) = seen
    assert run_rest == study_rest  # design, materials, chart, ReferenceSettings
    where = ("room", "distance_m", "angle_deg", "height_m")
    assert [getattr(run_view_, a) for a in where] == [getattr(study_view, a) for a in where]
    assert run_lengths == tuple(config.lengths_mm) and study_lengths == tuple(config.calibration_lengths_mm)


def test_only_the_calibrating_simulator_takes_reference_parameters():
    from grasspixel.errors import InputError

    baselines = {KEY: (baseline(), Viewpoint(1.0, 0.0))}
    with pytest.raises(InputError, match="reference_camera: acts on the spectral reference photographs"):
        SweepSimulator(baselines, LENGTHS).check(["reference_camera"])
    calibrating = CalibratingSimulator(baselines, LENGTHS, CALIBRATION)
    calibrating.check(["reference_camera", "reference_white_balance", "crop"])
    assert calibrating.applies("reference_camera", KEY) and not SweepSimulator(baselines, LENGTHS).applies(
        "reference_camera", KEY)
    with pytest.raises(InputError, match="calibration_method: 'annealing' is not known; allowed: fast, ga"):
        CalibratingSimulator(baselines, LENGTHS, CALIBRATION, "annealing")


def test_the_plan_counts_the_calibrations_and_each_distinct_reference_once():
    from grasspixel.calibrate import FastSettings

    baselines = {KEY: (baseline(), Viewpoint(1.0, 0.0))}
    simulator = CalibratingSimulator(baselines, LENGTHS, CALIBRATION)
    both = {"reference_camera": parameter_range("reference_camera"),
            "reference_white_balance": parameter_range("reference_white_balance")}
    assert simulator.distinct_references(KEY, both) == 4
    held = dict(both, reference_white_balance=parameter_range("reference_white_balance", levels=["spot"]))
    assert simulator.distinct_references(KEY, held) == 2  # every simulation, the nominal too, with spot
    assert simulator.distinct_references(KEY, {"crop": parameter_range("crop")}) == 1  # the baseline's
    parts = baseline().settings.part_count
    calibration = FastSettings().points_at_most * len(CALIBRATION) * parts
    assert simulator.calibration_renders_per_simulation(KEY) == calibration
    sweep = SweepSimulator(baselines, LENGTHS).renders_per_simulation(KEY)
    assert simulator.renders_per_simulation(KEY) == sweep + calibration
    plan = study_plan([both], SETTINGS, simulator.renders_per_simulation(KEY), simulator.reference_renders({KEY: both}),
                      calibration)
    assert plan.reference_renders == 4 * (len(CALIBRATION) + 1)
    assert plan.renders == plan.simulations * (sweep + calibration) + plan.reference_renders
