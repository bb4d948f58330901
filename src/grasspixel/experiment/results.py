"""The results directory of a run: every table through its one writer, the images, the manifest."""

from __future__ import annotations

import contextlib
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from grasspixel import __version__
from grasspixel.experiment.records import (SYNTHETIC_NOTICE, Calibration, Comparison, Mapping, Reference,
                                           RunState, SweepOutcome, image_stem)
from grasspixel.fileio import write_json

__all__ = ["write_results", "manifest", "jsonable", "provenance", "source_commit", "MANIFEST_SCHEMA_VERSION"]

#: Version of ``manifest.json``'s layout (docs/experiment.md, "manifest.json"): raised when a key
#: changes meaning or goes; new keys keep it. 1: the first manifest that states it (issue 25).
MANIFEST_SCHEMA_VERSION = 1


def write_results(state: RunState, reference: Reference, calibration: Calibration, sweeps: Sequence[SweepOutcome],
                  comparison: Comparison, mapping: Mapping, directory: Path | None = None,
                  closeups: dict[float, np.ndarray] | None = None, audience: Any = None) -> None:
    """The results directory's tables and images (``docs/experiment.md``), each through its one
    writer in :mod:`grasspixel.tables` or :mod:`grasspixel.render.output`, atomically, into
    ``directory`` (default the run's results directory); ``closeups`` (length -> image) go to
    ``closeups/closeup_<LL.LL>mm.exr`` and ``.png`` (:func:`grasspixel.tables.closeup_stem`), which the
    report shows; an ``audience`` (:class:`grasspixel.experiment.audience.Audience`, ``[display]``) to
    ``audience.csv``, ``shared_lut.csv`` and ``audience.json``."""
    from grasspixel.render.output import write_exr, write_png_preview
    from grasspixel.tables import (
        LengthNoise,
        closeup_stem,
        chart_check_document,
        comparison_document,
        comparison_rows,
        mapping_document,
        mapping_rows,
        write_chart_check_table,
        write_chart_table,
        write_comparison_table,
        write_lab_table,
        write_mapping_table,
        write_band_table,
        write_next_measurements_table,
        write_noise_table,
    )

    config = state.config
    out = state.out_dir if directory is None else Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    write_lab_table(out / "lab.csv", [s.series for s in sweeps])
    write_chart_table(out / "chart.csv", [s.chart for s in sweeps])
    estimator = state.simulator.sampling.estimator
    noise = [LengthNoise.from_measurement(s.view.key, estimator, n) for s in sweeps for n in s.noise_de00]
    if noise:  # a replaced sweep step may measure no noise
        write_noise_table(out / "noise.csv", noise)
    lab_tables = {"cg": "lab.csv"}
    if reference:
        keys = [s.view.key for s in sweeps if s.view.key in reference.series]
        write_lab_table(out / "lab_real.csv", [reference.series[k] for k in keys])
        write_chart_table(out / "chart_real.csv", [reference.charts[k] for k in keys])
        lab_tables["real"] = "lab_real.csv"
        write_json(out / "comparison.json", jsonable(comparison_document(
            mapping.comparisons, config.levels, config.tolerance, "lab.csv", "lab_real.csv", __version__)))
        write_comparison_table(out / "comparison.csv", comparison_rows(mapping.comparisons))
        write_json(out / "chart_check.json", jsonable(chart_check_document(comparison.chart_checks)))
        write_chart_check_table(out / "chart_check.csv", comparison.chart_checks)
        write_json(out / "calibration.json", jsonable({"calibrations": calibration.records,
                                                         "holdouts": calibration.holdouts}))
    write_json(out / "mapping.json", jsonable(mapping_document(mapping.mappings, config.levels, config.tolerance,
                                                                lab_tables, __version__)))
    write_mapping_table(out / "mapping.csv", mapping_rows(mapping.mappings, mapping.bands))
    if mapping.bands:  # the study's, so that the report (and a rebuilt one) shows them
        write_band_table(out / "bands.csv", mapping.bands)
    if mapping.next_measurements is not None:
        write_next_measurements_table(out / "next_measurements.csv", mapping.next_measurements)
    if reference.files is not None and Path(reference.files).is_dir():  # the reference's photographs
        import shutil

        shutil.copytree(reference.files, out / "reference", dirs_exist_ok=True)
    images = out / "images"
    for sweep in sweeps:
        for length, image in sweep.windows.items():
            stem = image_stem(*sweep.view.key, length)
            write_exr(images / f"{stem}.exr", image)
            write_png_preview(images / f"{stem}.png", np.clip(image, 0.0, None))
    if audience is not None:
        _write_audience(out, audience)
    for length, image in (closeups or {}).items():
        # the windows' exposure (the scene's: a white diffuser on the pixel top = 1), the same for
        # every length, so the pictures compare as the window images do
        write_exr(out / "closeups" / f"{closeup_stem(length)}.exr", image)
        write_png_preview(out / "closeups" / f"{closeup_stem(length)}.png", np.clip(image, 0.0, None))


def _write_audience(out: Path, audience: Any) -> None:
    """``audience.json`` always; ``audience.csv`` and ``shared_lut.csv`` when an environment got tables."""
    from grasspixel.tables import write_audience_table, write_lut_table

    rows, shared = audience.rows(), audience.shared_tables()
    if rows:
        write_audience_table(out / "audience.csv", rows)
        write_lut_table(out / "shared_lut.csv", shared)
    write_json(out / "audience.json", jsonable(audience.document(__version__)))


def manifest(state: RunState, reference: Reference, started: str, finished: str, wall_s: float) -> dict[str, Any]:
    """``manifest.json``: the experiment as read, versions, seeds, times and render counts."""
    config = state.config
    synthetic = config.synthetic_reference is not None
    from grasspixel.color.spaces import COLOR_BASIS
    from grasspixel.experiment.references import reference_record

    return {
        "schema_version": MANIFEST_SCHEMA_VERSION,
        "experiment": jsonable(config.source),
        "name": config.name,
        "mode": config.mode,
        "synthetic_reference": synthetic,
        "notice": f"{SYNTHETIC_NOTICE} ({config.synthetic_reference.kind})" if synthetic else None,
        "synthetic_reference_settings": reference.settings if synthetic else None,
        "versions": _versions(state.cluster),
        "seeds": {"render": config.seed, "reference": config.synthetic_reference.seed if synthetic else None},
        "quality": {"preset": config.quality_preset, "spp": config.spp, "material_model": config.material_model},
        "measurement": jsonable(state.simulator.sampling.as_dict()),
        "geometry": {"camera_height_m": config.camera_height_m, "pixel_top_height_m": config.pixel_top_height_m},
        "started": started,
        "finished": finished,
        "wall_s": round(wall_s, 3),
        "renders": state.cache.stats.misses,
        "cache_hits": state.cache.stats.hits,
        "cache_dir": str(state.cache.directory),
        "viewpoints": [{"environment": v.room, "distance_m": v.distance_m, "angle_deg": v.angle_deg}
                       for v in state.views],
        "lengths_mm": state.lengths_mm,
        "levels": config.levels,
        "tolerance": config.tolerance,
        "cluster": state.cluster,
        "reference": jsonable(reference_record(config, reference)),
        "color_basis": COLOR_BASIS,
        **provenance(),
    }


def provenance() -> dict[str, Any]:
    """Where and how a run was made: the command line and its working directory, the host and its
    cores, and the grasspixel source's git commit (None outside a git checkout)."""
    from grasspixel.experiment.distributed import available_cores

    return {
        "command_line": shlex.join(sys.argv),
        "working_directory": os.getcwd(),
        "host": {"name": platform.node(), "platform": platform.platform(), "cpu_count": os.cpu_count(),
                 "cores_available": available_cores()},
        "git": source_commit(),
    }


def source_commit(package_dir: Path | None = None) -> dict[str, Any] | None:
    """``{"commit", "dirty"}`` of the git checkout the grasspixel package is imported from, or None
    (an installed package, no git, or a package file the repository does not track: then the
    checkout around it is some other project's). ``dirty``: tracked files of the package changed."""
    import grasspixel

    folder = Path(package_dir or Path(grasspixel.__file__).parent)
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}  # this checkout, not a caller's

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=20,
                              env=env, check=True)
        return done.stdout.strip()

    try:
        git("ls-files", "--error-unmatch", "__init__.py")
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no", "--", "."))
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": dirty}


def jsonable(value: Any) -> Any:
    """``value`` with paths, arrays and numpy scalars made JSON-able."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _versions(cluster: dict[str, Any] | None = None) -> dict[str, str]:
    versions = {"grasspixel": __version__, "python": platform.python_version()}
    # from the installed distributions, not by importing them: importing Mitsuba before the render
    # stage has set up Dr.Jit's LLVM would leave the process with scalar_rgb only (a run that renders
    # nothing, such as a chain with a closed-form simulator, writes a manifest too)
    from importlib.metadata import PackageNotFoundError, version

    for name, distribution in (("mitsuba", "mitsuba"), ("drjit", "drjit"), ("numpy", "numpy"),
                               ("colour", "colour-science")):
        with contextlib.suppress(PackageNotFoundError):
            versions[name] = version(distribution)
    with contextlib.suppress(Exception):
        from grasspixel.render import active_variant

        versions["variant"] = active_variant() or ""
    if cluster is not None:  # the client renders nothing: the workers' variants
        versions["variant"] = ",".join(sorted({str(t.get("variant")) for t in cluster["tasks"]}))
    return versions
