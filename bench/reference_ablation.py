"""Why the calibrated RGB twin misses the spectral reference: one factor of the reference switched at a time.

The spectral reference (:mod:`grasspixel.reference`) differs from the RGB twin in several ways at
once: spectral light transport, the booth LED's spectrum, smooth grass albedo spectra, another
pixel's blade placement, the Nikon's sensitivities, the paper's white balance, sensor noise; and the
twin is corrected to the photographed chart with the paper's 9-term correction. This benchmark
photographs a few viewpoints (the booth by default) at the lengths 0, 7.5 and 15 mm, calibrates the
twin per viewpoint at D = {0, 15} mm exactly as ``grasspixel demo`` does (fast calibrator, thin
model, 8 spp, plantcv correction to the reference chart) and reports the verified dE00 at every length,
7.5 mm being the length the calibration never saw (where the demo's Table 3 maxima sit). Then it
switches ONE factor at a time and measures again:

``baseline``            the demo's reference;
``reference_seed``      the baseline with other render and sensor-noise seeds: the noise of every figure;
``no_sensor_noise``     shot and read noise off;
``same_blades``         the photographed pixel has the twin's blade placement (design seed offset 0);
``spot_white_balance``  the raw white-balanced on the pixel top's white, not at the paper's 4611 K / 0.907;
``colorimetric_camera`` the CIE 1931 observer as sensitivities (raw = XYZ, exact matrix to ACEScg);
``daylight_lamps``      the booth lamps are CIE daylight at 5000 K, the twin's lamp colour, not the LED;
``upsampled_grass``     the grass albedos are the twin's hidden RGB albedos upsampled (Jakob-Hanika),
                        not the smooth dye / pigment curves;
``linear_correction``   the baseline reference; the twin corrected to its chart by a 3x3 matrix;
``tight_calibration``   the baseline reference; the calibrator goes on until dE00 < 0.3 at D (or its
                        budget is spent) instead of stopping at the paper's criterion, dE00 < 1.0;
``twin_spp``            the baseline reference; the twin rendered at 4x its samples per pixel;
``rgb_like``            every reference switch above at once: what is left is spectral against
                        RGB transport (and the measurement itself);
``hdri_without_lamp``   (an HDRI environment, ``--environment classroom``) the map's own colours upsampled
                        with Mitsuba's D65, not white-balanced and lit by the classroom's lamps (CIE F3).

A factor "explains" what the mismatch loses when it is switched off: baseline minus variant, in the
worst dE00 over the lengths. Costs: the photographs are rendered spectrally in a child process and
cached (render cache and ``<cache>/spectral-reference``), the twin's renders too, so a second run
only measures.

Usage::

    python bench/reference_ablation.py                          # booth (1 m, 0) and (3 m, 60)
    python bench/reference_ablation.py --viewpoints 1:0 --variants baseline,rgb_like
    python bench/reference_ablation.py --spp 16 --twin-spp 8 --cache /tmp/ablation-cache
    python bench/reference_ablation.py --environment classroom --viewpoints 3:0 \
        --variants baseline,hdri_without_lamp,spot_white_balance,colorimetric_camera

Prints one JSON document and a readable line per variant.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

LENGTHS_MM = (0.0, 7.5, 15.0)
CALIBRATION_LENGTHS_MM = (0.0, 15.0)
VARIANTS = ("baseline", "reference_seed", "no_sensor_noise", "same_blades", "spot_white_balance",
            "colorimetric_camera", "daylight_lamps", "upsampled_grass", "linear_correction", "tight_calibration", "twin_spp", "rgb_like",
            "hdri_without_lamp")


def upsampled_albedo(scattering_color):
    """The twin's albedo of a scattering colour (ACEScg) as a Jakob-Hanika reflectance spectrum (D50)."""
    import colour
    import numpy as np

    from grasspixel.color.spaces import acescg_to_xyz
    from grasspixel.reference.spectra import WAVELENGTHS_NM, _on_grid, _shape
    from grasspixel.scene.materials import scattering_color_to_albedo

    xyz = acescg_to_xyz(scattering_color_to_albedo(np.asarray(scattering_color, dtype=float)), adapt_to_d50=True)
    d50 = colour.SDS_ILLUMINANTS["D50"].copy().align(_shape())
    sd = colour.XYZ_to_sd(xyz, method="Jakob 2019", illuminant=d50)
    values = np.clip(_on_grid(sd), 1e-4, 0.999)
    assert values.shape == WAVELENGTHS_NM.shape
    return values


#: The stopping dE00 of the ``tight_calibration`` variant (the paper's criterion is 1.0).
TIGHT_DELTA_E_STOP = 0.3
#: The twin's samples per pixel in the ``twin_spp`` variant, as a multiple of ``--twin-spp``.
TWIN_SPP_FACTOR = 4


@dataclasses.dataclass(frozen=True)
class Variant:
    """One row of the ablation: the reference's settings and spectra, the twin's correction method,
    the calibrator's stopping dE00 and the twin's spp factor."""

    settings: object
    spectra: object
    correction: str
    delta_e_stop: float
    twin_spp_factor: int = 1


def variant_reference(name: str, base_settings, base_spectra) -> Variant:
    """The :class:`Variant` called ``name``: the baseline with one factor switched (``rgb_like``: all
    the reference's)."""
    from grasspixel.calibrate.objective import DELTA_E_STOP
    from grasspixel.reference import spectra as spectra_module
    from grasspixel.reference.camera import COLORIMETRIC_CAMERA

    settings, scene_spectra, correction, stop = base_settings, base_spectra, "plantcv", DELTA_E_STOP
    noise_off = dataclasses.replace(settings.sensor, noise=False)
    if name == "reference_seed":
        settings = dataclasses.replace(settings, seed=settings.seed + 1000)
    switches = {"no_sensor_noise", "same_blades", "spot_white_balance", "colorimetric_camera", "daylight_lamps",
                "upsampled_grass"} if name == "rgb_like" else {name}
    if "no_sensor_noise" in switches:
        settings = dataclasses.replace(settings, sensor=noise_off)
    if "same_blades" in switches:
        settings = dataclasses.replace(settings, design_seed_offset=0)
    if "spot_white_balance" in switches:
        settings = dataclasses.replace(settings, white_balance="spot")
    if "colorimetric_camera" in switches:
        settings = dataclasses.replace(settings, camera=COLORIMETRIC_CAMERA)
    if "daylight_lamps" in switches:
        scene_spectra = dataclasses.replace(scene_spectra, light_spd=spectra_module.illuminant_spd(5000.0))
    if "upsampled_grass" in switches:
        # the scattering colours the grass spectra were fitted to (grasspixel.reference.spectra)
        scene_spectra = dataclasses.replace(scene_spectra, yellow_albedo=upsampled_albedo((1.12, 0.92, 0.18)),
                                            green_albedo=upsampled_albedo((0.38, 0.86, 0.33)))
    if name == "linear_correction":
        correction = "linear"
    if name == "hdri_without_lamp":
        scene_spectra = dataclasses.replace(scene_spectra, hdri_light_spd=None)
    if name == "tight_calibration":
        stop = TIGHT_DELTA_E_STOP
    return Variant(settings, scene_spectra, correction, stop, TWIN_SPP_FACTOR if name == "twin_spp" else 1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--viewpoints", default="1:0,3:60", help="d:theta pairs (m:deg)")
    parser.add_argument("--environment", default="iso3664", help="iso3664 (default) or classroom")
    parser.add_argument("--lengths", default=",".join(f"{v:g}" for v in LENGTHS_MM),
                        help="green lengths (mm), comma-separated; must include the calibration's 0 and 15")
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of {', '.join(VARIANTS)}")
    parser.add_argument("--spp", type=int, default=32, help="reference pixel-window samples per pixel")
    parser.add_argument("--chart-spp", type=int, default=16, help="reference chart samples per pixel")
    parser.add_argument("--twin-spp", type=int, default=8, help="twin samples per pixel (the demo's)")
    parser.add_argument("--model", default="thin", help="material model")
    parser.add_argument("--cache", default=None, help="render cache folder (default: the user's)")
    args = parser.parse_args()
    variants = [v for v in args.variants.split(",") if v]
    lengths = tuple(float(v) for v in args.lengths.split(","))
    if not set(CALIBRATION_LENGTHS_MM) <= set(lengths):
        parser.error(f"--lengths: {args.lengths} must include {', '.join(f'{v:g}' for v in CALIBRATION_LENGTHS_MM)}")
    if args.environment == "iso3664" and args.variants == parser.get_default("variants"):
        variants.remove("hdri_without_lamp")  # the booth has no HDRI
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f"--variants: unknown {', '.join(unknown)}; allowed: {', '.join(VARIANTS)}")

    import numpy as np

    from grasspixel.calibrate import calibrate, make_evaluator_factory
    from grasspixel.calibrate.objective import CalibrationTarget, length_key
    from grasspixel.measure.measurement import MeasurementSettings
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.reference import ReferenceSettings, default_spectra, spectral_reference
    from grasspixel.render.cache import RenderCache
    from grasspixel.scene import GrassMaterials, environment_from_name
    from grasspixel.scene.camera import read_viewpoint

    environment = environment_from_name(args.environment)
    views = [read_viewpoint(pair, "--viewpoints", room=args.environment) for pair in args.viewpoints.split(",")]
    design, materials = GrassPixelDesign(), GrassMaterials(model=args.model)
    cache = RenderCache(args.cache)
    base_settings = ReferenceSettings(pixel_spp=args.spp, chart_spp=args.chart_spp)
    base_spectra = default_spectra("spydercheckr24", args.environment)

    rows, start = [], time.perf_counter()
    for name in variants:
        variant = variant_reference(name, base_settings, base_spectra)
        began = time.perf_counter()
        series, charts, info = spectral_reference(views, lengths, design, materials, settings=variant.settings,
                                                  cache_dir=cache.directory, spectra=variant.spectra,
                                                  environments={args.environment: environment})
        photographed = time.perf_counter() - began
        twin_sampling = MeasurementSettings(quality="draft", spp=args.twin_spp * variant.twin_spp_factor, seed=0,
                                            chart="spydercheckr24", correction_method=variant.correction)
        factory = make_evaluator_factory(environment=environment, settings=twin_sampling, chart="spydercheckr24",
                                         design=design, materials=materials, height_m=1.7, cache=cache,
                                         correction_method=variant.correction)
        for view, lab_series, chart in zip(views, series, charts):
            began = time.perf_counter()
            evaluator = factory(CalibrationTarget(lab_series, chart, CALIBRATION_LENGTHS_MM))
            result = calibrate(evaluator, method="fast", require_criterion=False, delta_e_stop=variant.delta_e_stop)
            by_length = next(iter(result.delta_e.values()))
            errors = [float(by_length[length_key(v)]) for v in lengths]
            rows.append({"variant": name, "distance_m": view.distance_m, "angle_deg": view.angle_deg,
                         "delta_e00": dict(zip((f"{v:g}" for v in lengths), [round(e, 3) for e in errors])),
                         "max": round(max(errors), 3), "mean": round(float(np.mean(errors)), 3),
                         "reference_cached": info["cached"], "photograph_s": round(photographed, 1),
                         "calibrate_s": round(time.perf_counter() - began, 1), "twin_renders": result.renders})
            evaluator.simulator.release()
            print(f"{name:20s} ({view.distance_m:g} m, {view.angle_deg:g} deg): dE00 "
                  + ", ".join(f"{v:g} mm {e:.2f}" for v, e in zip(lengths, errors)), file=sys.stderr)

    baseline = {(r["distance_m"], r["angle_deg"]): r for r in rows if r["variant"] == "baseline"}
    for row in rows:
        base = baseline.get((row["distance_m"], row["angle_deg"]))
        row["explained_max"] = None if base is None else round(base["max"] - row["max"], 3)
    result = {"viewpoints": args.viewpoints, "environment": args.environment, "lengths_mm": list(lengths),
              "calibration_lengths_mm": list(CALIBRATION_LENGTHS_MM), "reference_spp": args.spp,
              "reference_chart_spp": args.chart_spp, "twin_spp": args.twin_spp, "model": args.model,
              "rows": rows, "wall_s": round(time.perf_counter() - start, 1)}
    print(json.dumps(result, indent=2))
    for name in variants:
        mine = [r for r in rows if r["variant"] == name]
        print(f"{name:20s} max dE00 " + ", ".join(
            f"({r['distance_m']:g} m, {r['angle_deg']:g} deg) {r['max']:.2f}"
            + ("" if r["explained_max"] is None or name == "baseline" else f" [{r['explained_max']:+.2f}]")
            for r in mine))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
