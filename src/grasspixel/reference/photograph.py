"""Simulated photographs of the paper's experiment: render spectrally, expose, develop, write TIFFs.

:func:`spectral_reference` is the orchestrator (pvlib style, named steps), one viewpoint at a time:

1. ``scenes``: the twin's scenes (:func:`grasspixel.scene.build_scene`) of a pixel with *its own*
   blade placement (design seed + :attr:`ReferenceSettings.design_seed_offset`), written with
   spectra (:class:`~grasspixel.reference.spectral.SpectralScene`: the booth LED, the classroom's
   fluorescent lamps, the grass and chart spectra of :mod:`grasspixel.reference.spectra`);
2. ``render``: Mitsuba's spectral variant renders the pixel window at every length and the chart
   window once, straight into the camera's raw channels (``specfilm``); each window is cached in the
   render cache, so a stopped run resumes;
3. ``expose`` and ``develop`` (:mod:`grasspixel.reference.camera`): gray-card exposure, shot and read
   noise drawn afresh for every photo (the chart's rendered light is shared by the photos of a
   viewpoint, its sensor noise is not), white balance at the paper's temperature and tint, the IDT
   matrix to ACEScg;
4. ``write``: one 16-bit ACEScg TIFF per length: a canvas spanning the pixel and the chart beside
   it (pixels outside the two rendered windows are black, not rendered), and ``session.toml``,
   the photo-session file of ``docs/photos.md``, with the chart corners and the crop (the twin's
   measurement window) in canvas pixels; ``direct.json`` holds the Lab the simulator computes
   from its float images with the patch boxes it knows (no corner homography), which
   ``grasspixel measure`` must reproduce from the files.

Mitsuba's variant is process-wide and the twin renders in RGB, so the photographs are made in a
child process (``multiprocessing`` spawn) whose variant is spectral; the parent only measures the
written photos with :func:`grasspixel.photos.session.measure_session`, exactly as real ones. The
whole reference is keyed by a hash of its inputs: a complete one is found and not rendered again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.errors import InputError, RenderError
from grasspixel.measure.measurement import setting_default
from grasspixel.reference.camera import CAMERA_SENSITIVITIES, CAMERAS, Development, SensorSettings, \
    camera_response, camera_sensitivities, describe_camera, develop, development_for, expose_raw, gray_card_exposure
from grasspixel.reference.spectral import SceneSpectra, SpectralScene, white_radiance_spd
from grasspixel.scene.camera import Viewpoint
from grasspixel.tables import viewpoint_stem

__all__ = ["REFERENCE_VERSION", "ReferenceSettings", "view_environments", "PhotoJob", "photographed_reference",
           "WHITE_BALANCES", "default_spectra", "view_development", "reference_key", "photograph_views", "spectral_reference",
           "copy_photographs", "experiment_reference_settings", "experiment_reference", "REFERENCE_NOTICE"]

#: Bumped whenever the photographs for the same inputs would change (part of the reference key).
REFERENCE_VERSION = 5  # 2: the session keeps flagged patches (render noise); 3: the paper's crop (measure.crop);
# 4: the classroom lit by its fluorescent lamps (spectra.hdri_light_spd); 5: the photographs show the pixel
# as it is seen with its grass, and the grass spectra are those of the demo's dense yellow grass
#: What every output says about this reference.
REFERENCE_NOTICE = ("spectral camera simulation (Mitsuba spectral, LED / HDRI spectra, Nikon 5100 "
                    "sensitivities, raw noise, RawTherapee-style development)")


#: The raw developer's white balance: the paper's setting, or a spot on the pixel top's white.
WHITE_BALANCES = ("paper", "spot")


@dataclass(frozen=True)
class ReferenceSettings:
    """Settings of the simulated photographs.

    Parameters
    ----------
    design_seed_offset
        The photographed pixel's blade placement seed is the twin's + this (another physical pixel
        of the same design, as the real one is).
    pixel_spp, chart_spp
        Samples per pixel of the pixel windows and of the chart (the chart is diffuse and lit
        directly: it converges with fewer).
    seed
        Render and sensor-noise seed.
    sensor
        :class:`~grasspixel.reference.camera.SensorSettings`.
    margin_px
        Black border of the canvas around the two rendered windows.
    crop, crop_size
        The crop of the session file (:func:`grasspixel.measure.crop.pixel_crop`): the same
        definition as the twin's measurement (default: the measurement's default).
    pixel_top_height_m
        Height of the foundation top above the floor (default: the scene's, the frame on the floor).
    camera
        The camera's sensitivities, one of :data:`~grasspixel.reference.camera.CAMERAS` (the
        stand-in Nikon; the CIE 1931 observer is a colorimetric camera, for ablation studies).
    white_balance
        ``"paper"``: the paper's colour temperature and tint per environment
        (:func:`~grasspixel.reference.camera.development_for`); ``"spot"``: multipliers taken on
        the raw of a white on the pixel top (a camera that white-balances perfectly), the IDT
        still fitted at the paper's temperature.
    """

    design_seed_offset: int = 1
    pixel_spp: int = 32
    chart_spp: int = 16
    seed: int = 12345
    sensor: SensorSettings = field(default_factory=SensorSettings)
    margin_px: int = 8
    crop: str = field(default_factory=lambda: setting_default("crop"))
    crop_size: float = field(default_factory=lambda: setting_default("crop_size"))
    pixel_top_height_m: float = 0.30
    camera: str = CAMERA_SENSITIVITIES
    white_balance: str = "paper"

    def __post_init__(self) -> None:
        if self.camera not in CAMERAS:
            raise InputError(f"camera: {self.camera!r} is not a known camera; allowed: {', '.join(CAMERAS)}")
        if self.white_balance not in WHITE_BALANCES:
            raise InputError(f"white_balance: {self.white_balance!r} is not allowed; allowed: "
                             f"{', '.join(WHITE_BALANCES)}")


def view_development(environment_name: str, white_raw: Any, settings: ReferenceSettings) -> Development:
    """The development of a view: the paper's (:func:`development_for`) or a spot on ``white_raw``."""
    development = development_for(environment_name)
    if settings.white_balance == "spot":
        return Development.spot(white_raw, temperature_k=development.temperature_k)
    return development


def view_environments(views: Sequence[Viewpoint], settings: ReferenceSettings,
                      environments: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The lighting environment of each room the photographed ``views`` stand in, by room name.

    Every view names its room (:attr:`grasspixel.scene.camera.Viewpoint.room`); ``environments``
    gives the environment of a room where it is not the room record's own (an experiment's
    ``[[environments]]``: an HDRI with its rotation and scale); any other room is built from its
    record (:func:`grasspixel.scene.lighting.environment_from_name`) with the pixel top at
    ``settings.pixel_top_height_m``.
    """
    from grasspixel.scene.lighting import environment_from_name

    given = dict(environments or {})
    found: dict[str, Any] = {}
    for view in views:
        if view.room is None:
            raise InputError(f"views: {view} names no room; a photographed viewpoint needs its room")
        if view.room not in found:
            found[view.room] = (given[view.room] if view.room in given
                                else environment_from_name(view.room, settings.pixel_top_height_m))
    return found


def default_spectra(chart: str = "spydercheckr24", environment_name: str = "iso3664") -> SceneSpectra:
    """The booth LED, the yellow PLA and green PP albedos, the chart's reflectances, and the light of
    ``environment_name``'s HDRI (the classroom's lamps, :func:`~grasspixel.reference.spectra.hdri_light_spd`)."""
    import grasspixel.reference.spectra as spectra

    return SceneSpectra(light_spd=spectra.booth_led_spd(), yellow_albedo=spectra.grass_albedo("yellow"),
                        green_albedo=spectra.grass_albedo("green"),
                        chart_reflectances=spectra.chart_reflectances(chart),
                        hdri_light_spd=spectra.hdri_light_spd(environment_name))


def reference_key(views: Sequence[Viewpoint], lengths_mm: Sequence[float], design: Any, materials: Any,
                  chart: str, settings: ReferenceSettings,
                  spectra: SceneSpectra | None = None, environments: Mapping[str, Any] | None = None) -> str:
    """SHA-256 of everything that determines the photographs (hex); ``environments`` as in
    :func:`view_environments`.

    Mitsuba's version is read from the package metadata: importing Mitsuba (and Dr.Jit) here, before
    :func:`grasspixel.render.backend.ensure_mitsuba`, would start Dr.Jit without its LLVM path.
    """
    from importlib import metadata

    from grasspixel import __version__
    from grasspixel.scene.assemble import SCENE_VERSION

    lights = view_environments(views, settings, environments)
    payload = {
        "version": REFERENCE_VERSION, "grasspixel": __version__, "mitsuba": metadata.version("mitsuba"),
        "scene_version": SCENE_VERSION,
        "views": [[v.room, lights[v.room].describe(), v.distance_m, v.angle_deg, float(v.height_m)]
                  for v in views],
        "lengths_mm": [float(v) for v in lengths_mm],
        "design": asdict(design), "materials": materials.describe(), "chart": chart,
        "settings": asdict(settings),
        "spectra": [(spectra or default_spectra(chart, v.room)).describe() for v in views],
    }
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _view_id(view: Viewpoint) -> int:
    """A stable integer of a view (room, distance, azimuth), < 2**30."""
    text = f"{view.room}|{float(view.distance_m)!r}|{float(view.angle_deg)!r}"
    return int(hashlib.sha256(text.encode()).hexdigest()[:7], 16)


def _canvas(windows: Sequence[Sequence[int]], margin: int, frame: tuple[int, int]) -> tuple[int, int, int, int]:
    x0 = max(0, min(w[0] for w in windows) - margin)
    y0 = max(0, min(w[1] for w in windows) - margin)
    x1 = min(frame[0], max(w[2] for w in windows) + margin)
    y1 = min(frame[1], max(w[3] for w in windows) + margin)
    return x0, y0, x1, y1


def _chart_corners(scene: Any) -> list[list[float]]:
    """Outer corners of the four corner patches (top-left, top-right, bottom-right, bottom-left), px."""
    chart = scene.chart.chart
    quads = scene.chart_patch_quads_px  # vertices (x0, y0), (x1, y0), (x1, y1), (x0, y1) of each patch
    grid = [tuple(g) for g in np.asarray(chart.grid).tolist()]
    last_row, last_col = chart.rows - 1, chart.columns - 1
    picks = [((0, 0), 0), ((0, last_col), 1), ((last_row, last_col), 2), ((last_row, 0), 3)]
    return [quads[grid.index(cell), vertex].tolist() for cell, vertex in picks]


def _write_session(path: Path, entries: list[dict], chart: str, crop: str = "") -> None:
    from grasspixel.fileio import write_text

    lines = ["# Simulated photographs (synthetic reference, not real measurements): grasspixel.reference",
             "[session]", 'name = "spectral reference"', f'chart = "{chart}"', 'correction = "plantcv"',
             "# A rendered patch's pixels scatter with the renderer's noise (an HDRI sky seen by a diffuse patch",
             "# at 16 spp: 26 % per pixel (median), flagged 'nonuniform'; the booth: 8 %), which leaves a patch",
             "# mean of ~300 px within ~1.5 %: keep them (a real photo's patches are smooth).",
             "exclude_flagged = false", ""]
    if crop:
        lines[1:1] = [f"# Each crop is the twin's measured window in canvas pixels: crop {crop} (grasspixel.measure.crop)."]
    for entry in entries:
        lines += ["[[viewpoint]]", f'environment = "{entry["environment"]}"',
                  f'distance_m = {entry["distance_m"]!r}', f'angle_deg = {entry["angle_deg"]!r}',
                  "crop = [" + ", ".join(str(int(v)) for v in entry["crop"]) + "]",
                  "chart_corners = [" + ", ".join(f"[{x!r}, {y!r}]" for x, y in entry["corners"]) + "]", ""]
        for length, file in entry["photos"]:
            lines += ["  [[viewpoint.photo]]", f"  length_mm = {float(length)!r}", f'  file = "{file}"', ""]
    write_text(path, "\n".join(lines))


def _direct_lab(images: list[NDArray], boxes: NDArray, crop: Sequence[int], inset: float = 0.25) -> tuple:
    """The simulator's own measurement: known patch boxes, plantcv drift fit to the first photo, Lab."""
    from grasspixel.color import fit_correction
    from grasspixel.measure.window import image_to_lab, patch_means

    reference = patch_means(images[0], boxes, inset=inset)
    labs = []
    for index, image in enumerate(images):
        correction = None if index == 0 else fit_correction(patch_means(image, boxes, inset=inset), reference,
                                                            method="plantcv")
        labs.append(image_to_lab(image, correction, crop))
    return np.array(labs), reference


@dataclass(frozen=True)
class PhotoJob:
    """What :func:`photograph_views` photographs, and how (the child process's job, sent on its stdin).

    Parameters
    ----------
    views, lengths_mm
        The viewpoints (each with its room) and the green lengths photographed at each.
    design, materials
        The twin's pixel design (its seed is offset for the photographed pixel) and material model.
    chart, settings
        Chart beside the pixel, :class:`ReferenceSettings`.
    out_dir
        Folder of the photographs, ``session.toml`` and ``direct.json``.
    cache_dir
        Render cache folder (None: the default).
    spectra
        :class:`~grasspixel.reference.spectral.SceneSpectra` (None: :func:`default_spectra`).
    environments
        The environment of each room of ``views`` (:func:`view_environments`).
    """

    views: tuple[Viewpoint, ...]
    lengths_mm: tuple[float, ...]
    design: Any
    materials: Any
    chart: str
    settings: ReferenceSettings
    out_dir: Path
    cache_dir: Any = None
    spectra: SceneSpectra | None = None
    environments: Mapping[str, Any] = field(default_factory=dict)


def photograph_views(job: PhotoJob, progress: Callable[[int], None] | None = None,
                     costs: dict | None = None, on_view: Callable[[dict], None] | None = None) -> Path:
    """Render, expose, develop and write every photo of ``job`` into ``job.out_dir`` (spectral variant).

    Must run in a process whose Mitsuba variant is spectral (or not yet set). Returns the session
    file. ``progress`` is called with the number of windows rendered; ``costs`` (a dict) receives
    the render cache's costs by kind (:attr:`grasspixel.render.cache.RenderCache.costs`);
    ``on_view`` is called with each viewpoint's session entry as soon as its photos are written.
    """
    from grasspixel.fileio import write_json
    from grasspixel.render.backend import ensure_mitsuba, select_variant
    from grasspixel.render.cache import RenderCache
    from grasspixel.render.service import RenderService

    variant = select_variant(spectral=True)
    ensure_mitsuba(variant)
    # the spectral reference stays on Mitsuba's spectral mode, whatever engine the twin uses
    service = RenderService("mitsuba", RenderCache(job.cache_dir), variant=variant)
    photo_design = dataclasses.replace(job.design, seed=int(job.design.seed) + int(job.settings.design_seed_offset))

    def render(scene: SpectralScene, window: Sequence[int], spp: int, seed: int) -> NDArray[np.float32]:
        image = service.render_window(scene, window, spp, seed, scene.description.default_max_depth)
        if progress is not None:
            progress(1)
        return image

    entries, direct = [], []
    for view in job.views:
        entry, described = _photograph_view(job, view, photo_design, render)
        entries.append(entry)
        if on_view is not None:
            on_view(entry)
        direct.append(described)
    session = Path(job.out_dir) / "session.toml"
    _write_session(session, entries, job.chart, f"{job.settings.crop!r}, size {job.settings.crop_size:g}")
    write_json(Path(job.out_dir) / "direct.json", {"viewpoints": direct,
                                                   "variant": variant, "design_seed": photo_design.seed,
                                                   "settings": asdict(job.settings)})
    if costs is not None:
        costs.update(service.cache.costs)
    return session


def _photograph_view(job: PhotoJob, view: Viewpoint, photo_design: Any,
                     render: Callable[..., NDArray[np.float32]]) -> tuple[dict, dict]:
    """Photograph one viewpoint at every length: its session entry and its ``direct.json`` entry."""
    from grasspixel.render.engine import FRAME_HEIGHT_PX, FRAME_WIDTH_PX
    from grasspixel.render.output import write_tiff16
    from grasspixel.scene import build_chart_scene, build_scene
    from grasspixel.measure.crop import pixel_crop, seen_pixel_window_px

    settings = job.settings
    viewpoint = dataclasses.replace(view, room=None)  # the scene's camera; the scene holds the room's light
    environment = job.environments[view.room]
    spectra = dataclasses.replace(job.spectra or default_spectra(job.chart, view.room),
                                  sensitivities=camera_sensitivities(settings.camera))
    spectral_chart = SpectralScene(build_chart_scene(viewpoint, environment, job.chart, design=photo_design,
                                                     pixel_top_height_m=settings.pixel_top_height_m), spectra)
    chart_scene = spectral_chart.description
    white = white_radiance_spd(environment, spectra)
    exposure = gray_card_exposure(white, settings.sensor, camera=settings.camera)
    development = view_development(view.room, camera_response(white, settings.camera), settings)
    chart_window = tuple(int(v) for v in chart_scene.chart_window_px)
    # Seeds from the view itself, not its place in the list: a run over a subset of the views
    # (a held-out study) finds the same renders in the cache and draws the same sensor noise.
    view_id = _view_id(view)
    seed = (int(settings.seed) + view_id) % 2**31
    chart_raw = render(spectral_chart, chart_window, settings.chart_spp, seed)
    rng = np.random.default_rng([int(settings.seed), view_id])
    images, photos, crop, canvas = [], [], None, None
    stem = viewpoint_stem(view.room, view.distance_m, view.angle_deg)  # zero-padded: they sort
    for length in job.lengths_mm:
        scene = SpectralScene(build_scene(photo_design, float(length), viewpoint, environment, job.materials,
                                          chart=job.chart, pixel_top_height_m=settings.pixel_top_height_m), spectra)
        # the pixel as it is seen (its top and its grass up to the longest green, which bounds the
        # top's own box too), so that any crop of measure.crop lies inside the photographed region
        pixel_window = seen_pixel_window_px(scene.description)
        if canvas is None:
            canvas = _canvas([pixel_window, chart_window], settings.margin_px, (FRAME_WIDTH_PX, FRAME_HEIGHT_PX))
            # the photographs are measured in the twin's crop (measure.crop), the same definition
            square = pixel_crop(scene.description, settings.crop, settings.crop_size)
            crop = (square[0] - canvas[0], square[1] - canvas[1], square[2] - canvas[0], square[3] - canvas[1])
            paste = (pixel_window[0] - canvas[0], pixel_window[1] - canvas[1],
                     pixel_window[2] - canvas[0], pixel_window[3] - canvas[1])
        raw = np.zeros((canvas[3] - canvas[1], canvas[2] - canvas[0], 3))
        cx, cy = chart_window[0] - canvas[0], chart_window[1] - canvas[1]
        raw[cy:cy + chart_raw.shape[0], cx:cx + chart_raw.shape[1]] = chart_raw
        pixel_raw = render(scene, pixel_window, settings.pixel_spp, seed + 1 + int(round(float(length) * 100)))
        raw[paste[1]:paste[3], paste[0]:paste[2]] = pixel_raw
        noisy = expose_raw(raw, exposure, settings.sensor, rng, origin_px=(canvas[0], canvas[1]))
        image = develop(noisy, development, settings.camera)
        name = f"{stem}/L{float(length):05.2f}.tif"
        write_tiff16(Path(job.out_dir) / name, image)
        images.append(image)
        photos.append((float(length), name))
    boxes = np.asarray(chart_scene.chart_patch_boxes_px, dtype=np.float64) - np.array([canvas[0], canvas[1]] * 2)
    corners = (np.asarray(_chart_corners(chart_scene)) - np.array(canvas[:2])).tolist()
    labs, chart_means = _direct_lab(images, boxes, crop)
    where = {"environment": view.room, "distance_m": float(view.distance_m),
             "angle_deg": float(view.angle_deg)}
    return ({**where, "crop": crop, "corners": corners, "photos": photos},
            {**where, "lengths_mm": [float(v) for v in job.lengths_mm], "lab": labs.tolist(),
             "chart_rgb": chart_means.tolist(), "canvas_px": list(canvas), "exposure": exposure,
             "camera": describe_camera(settings.sensor, development, settings.camera),
             "spectra": spectra.describe()})


def _child_main(argv: Sequence[str]) -> int:
    """Entry of the photographing process: ``python -m grasspixel.reference.photograph -``.

    The job comes on stdin, written there by the parent (:func:`_photograph_in_child`), never from
    a file: a job file in the cache folder was unpickled, so whoever could write there ran code in
    the next run (issue 25). A pipe only the parent holds cannot be planted.
    """
    import pickle
    import sys

    if list(argv) != ["-"]:
        print("usage: python -m grasspixel.reference.photograph -  (the job on stdin, from the parent process)",
              file=sys.stderr)
        return 2
    job = pickle.load(sys.stdin.buffer)

    def tick(count: int) -> None:
        print(f"progress {count}", flush=True)

    def view_done(entry: dict) -> None:  # the parent measures this viewpoint while the next is rendered
        print("view " + json.dumps(entry), flush=True)

    costs: dict = {}
    photograph_views(job, progress=tick, costs=costs, on_view=view_done)
    # what the renders cost (the parent's plan journal and the machine's render rates)
    print("costs " + json.dumps({k: [c.renders, c.samples, c.seconds] for k, c in costs.items()}), flush=True)
    print("done", flush=True)
    sys.stdout.flush()
    return 0


def _photograph_in_child(job: PhotoJob, progress: Callable[[int], None] | None,
                         on_view: Callable[[dict], None] | None = None) -> dict[str, list[float]]:
    """Run :func:`photograph_views` on ``job`` in a process of its own (Mitsuba's variant is
    process-wide and this one renders RGB); its progress lines are passed on to ``progress``, each
    finished viewpoint's session entry to ``on_view``.
    Returns the child's render costs by kind (``[renders, samples, seconds]``)."""
    import atexit
    import pickle
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-m", "grasspixel.reference.photograph", "-"],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # The parent may go on while the photographs are made (the runner's pipeline) and stop on an
    # error of its own: the child must not outlive it (its renders already done stay cached).
    atexit.register(_end_child, process)
    # The child reads the whole job before it prints anything, so writing it all first cannot block.
    process.stdin.buffer.write(pickle.dumps(job))
    process.stdin.close()
    done, costs = False, {}
    for line in process.stdout:
        if line.startswith("progress ") and progress is not None:
            progress(int(line.split()[1]))
        if line.startswith("view ") and on_view is not None:
            on_view(json.loads(line[len("view "):]))
        if line.startswith("costs "):
            costs = json.loads(line[len("costs "):])
        done = done or line.strip() == "done"
    stderr = process.stderr.read()
    if process.wait() != 0 or not done:
        tail = " | ".join(line for line in stderr.strip().splitlines()[-3:])
        raise RenderError(f"spectral reference: the photographing process failed (exit {process.returncode}): "
                          f"{tail}")
    atexit.unregister(_end_child)
    return costs


def _end_child(process: Any) -> None:
    """At the parent's exit: end a photographing process that is still running."""
    if process.poll() is None:
        process.kill()
        process.wait()


def spectral_reference(views: Sequence[Viewpoint], lengths_mm: Sequence[float], design: Any, materials: Any,
                       chart: str = "spydercheckr24", settings: ReferenceSettings = ReferenceSettings(),
                       cache_dir: Any = None,
                       progress: Callable[[int], None] | None = None,
                       spectra: SceneSpectra | None = None,
                       environments: Mapping[str, Any] | None = None) -> tuple[list, list, dict]:
    """The spectral reference of ``views``: photographs made (or found cached), then measured.

    Parameters
    ----------
    views, lengths_mm
        What to photograph: viewpoints with their rooms, and the lengths.
    design, materials
        The twin's pixel design (its seed is offset for the photographed pixel) and material model
        (the grass colours are replaced by the spectra).
    chart, settings
        Chart beside the pixel, :class:`ReferenceSettings`.
    cache_dir
        Render cache folder; the photographs go to ``<cache>/spectral-reference/<key>``
        (:func:`copy_photographs` copies them into a run's ``reference/``).
    progress
        Called with the number of windows rendered.
    spectra
        The scene's spectra for every view (default: :func:`default_spectra` of each view's
        environment); the camera's sensitivities are always ``settings.camera``'s.
    environments
        The environment of a room where it is not the room record's own (:func:`view_environments`).

    Returns
    -------
    (list of LabSeries, list of ChartMeasurement, dict)
        What ``grasspixel measure`` makes of the photographs, and a description (key, folder,
        whether it was cached, the camera).
    """
    job = PhotoJob(tuple(views), tuple(float(v) for v in lengths_mm), design, materials, chart, settings, Path(),
                   cache_dir=cache_dir, spectra=spectra, environments=view_environments(views, settings, environments))
    return photographed_reference(job, progress)


def photographed_reference(job: PhotoJob, progress: Callable[[int], None] | None = None,
                           on_view: Callable[[Any, Any], None] | None = None) -> tuple[list, list, dict]:
    """:func:`spectral_reference` of ``job`` (its ``environments`` those of
    :func:`view_environments`; its ``out_dir`` is replaced by the reference's folder in the render
    cache, ``<cache>/spectral-reference/<key>``).

    ``on_view`` is called with each viewpoint's ``(LabSeries, ChartMeasurement)``, in the order of
    the job's views, as soon as it is measured: while the photographing process renders the next
    viewpoint, so that a caller can start on this one (the runner's pipeline,
    :func:`grasspixel.experiment.references.reference_from_spectral_photographs`).
    """
    from grasspixel.fileio import write_json
    from grasspixel.photos.session import SessionMeasurement, load_session, measure_session
    from grasspixel.render.cache import RenderCache

    cache = RenderCache(job.cache_dir)
    key = reference_key(job.views, job.lengths_mm, job.design, job.materials, job.chart, job.settings, job.spectra,
                        job.environments)
    folder = Path(cache.directory) / "spectral-reference" / key[:24]
    complete = folder / "complete.json"
    cached = complete.is_file()
    costs, started = {}, time.perf_counter()
    if not cached:
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        crop_text = f"{job.settings.crop!r}, size {job.settings.crop_size:g}"  # as photograph_views writes it
        viewpoints: list[Any] = []
        warnings: list[str] = []

        def measure(entry: dict) -> None:  # one viewpoint, while the child renders the next
            viewpoint, notes = _measure_entry(folder, entry, job.chart, crop_text)
            viewpoints.append(viewpoint)
            warnings.extend(notes)
            if on_view is not None:
                on_view(viewpoint.lab_series, viewpoint.chart)

        costs = _photograph_in_child(dataclasses.replace(job, out_dir=folder, cache_dir=cache.directory), progress,
                                     on_view=measure)
        write_json(complete, {"key": key})
        # each viewpoint is measured alone, as measure_session measures it within the whole session
        measured = SessionMeasurement(session=load_session(folder / "session.toml"), viewpoints=tuple(viewpoints),
                                      warnings=tuple(warnings))
    child_s = time.perf_counter() - started  # the photographs' process, all in
    if cached:
        measured = measure_session(load_session(folder / "session.toml"))
        for viewpoint in measured.viewpoints if on_view is not None else ():
            on_view(viewpoint.lab_series, viewpoint.chart)
    info = {"kind": "spectral", "notice": REFERENCE_NOTICE, "key": key, "folder": str(folder), "cached": cached,
            "costs": costs, "seconds": child_s,
            "direct": json.loads((folder / "direct.json").read_text()), "warnings": list(measured.warnings)}
    return measured.lab_series(), measured.charts(), info


def _measure_entry(folder: Path, entry: dict, chart: str, crop_text: str) -> tuple[Any, tuple[str, ...]]:
    """One viewpoint of a spectral reference measured as :func:`measure_session` measures it in the
    whole session (its viewpoints are measured independently): from a session file of this
    viewpoint alone, written beside ``session.toml`` (the photos' paths are relative to it) and
    removed once read. Returns its ``PhotoViewpoint`` and warning lines."""
    from grasspixel.photos.session import load_session, measure_session

    path = folder / f".measuring-{viewpoint_stem(entry['environment'], entry['distance_m'], entry['angle_deg'])}.toml"
    _write_session(path, [entry], chart, crop_text)
    try:
        # named as the whole session, so that a message about a photo names the file a user has
        session = dataclasses.replace(load_session(path), path=folder / "session.toml")
    finally:
        path.unlink()
    measured = measure_session(session)
    return measured.viewpoints[0], measured.warnings


def copy_photographs(info: Mapping[str, Any], out_dir: str | os.PathLike) -> Path:
    """Copy the photographs and ``session.toml`` of a :func:`spectral_reference` (its ``info``) into
    ``out_dir`` (``reference/`` of a run), replacing what was there; returns ``out_dir``."""
    target = Path(out_dir)
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(Path(info["folder"]), target, ignore=shutil.ignore_patterns("complete.json"))
    return target


def experiment_reference_settings(config: Any) -> ReferenceSettings:
    """The :class:`ReferenceSettings` of an experiment's ``[synthetic_reference] kind = "spectral"``
    (its seed, spp, blade-placement offset and sensor noise; the measurement's crop; the pixel's
    height): what :func:`experiment_reference` photographs with, and what the sensitivity study's
    calibrating simulator starts from before it sets a reference-stage parameter
    (:class:`grasspixel.uncertainty.simulators.CalibratingSimulator`)."""
    spec = config.synthetic_reference
    return ReferenceSettings(seed=int(spec.seed), pixel_spp=int(spec.spp),
                             design_seed_offset=int(spec.design_seed_offset),
                             sensor=SensorSettings(noise=bool(spec.sensor_noise)),
                             crop=config.crop, crop_size=float(config.crop_size),
                             pixel_top_height_m=float(config.pixel_top_height_m))


def experiment_reference(config: Any, views: Sequence[Any], environments: dict, design: Any, cache: Any,
                         out_dir: str | os.PathLike, advance: Callable[[float], None] | None = None,
                         on_view: Callable[[tuple, Any, Any], None] | None = None) -> tuple[dict, dict, dict]:
    """The runner's ``reference`` step for ``[synthetic_reference] kind = "spectral"``.

    Photographs every view of the run (``views``: the runner's viewpoints, each with its room;
    ``environments``: the run's environments by room name), writes the photographs and the session file to
    ``<out_dir>/reference/`` and returns the measured Lab series and reference charts by
    ``(environment, distance_m, angle_deg)`` and the manifest's description of the reference.
    ``advance`` is called with the number of windows rendered; the photographing process's renders
    and wall time go into ``cache.costs`` as kind ``spectral-reference:MODEL``. ``on_view`` is
    called with each viewpoint's key, Lab series and chart as soon as it is measured
    (:func:`photographed_reference`).
    """
    from grasspixel.scene import GrassMaterials

    lengths = list(config.lengths_mm)
    materials = GrassMaterials(model=config.material_model, scattering_radius_mm=config.scattering_radius_mm)
    settings = experiment_reference_settings(config)
    reference_views = [dataclasses.replace(v, height_m=float(config.camera_height_m)) for v in views]
    measured = None if on_view is None else (
        lambda s, c: on_view((s.environment, s.distance_m, s.angle_deg), s, c))
    lights = view_environments(reference_views, settings, {v.room: environments[v.room] for v in views})
    job = PhotoJob(tuple(reference_views), tuple(float(v) for v in lengths), design, materials, config.chart,
                   settings, Path(), cache_dir=cache.directory, environments=lights)
    series, charts, info = photographed_reference(job, advance, on_view=measured)
    copy_photographs(info, Path(out_dir) / "reference")
    if info.get("costs"):  # the photographs' process, all in, is the cost of its renders (the plan's rates)
        from grasspixel.render.cache import RenderCost

        renders = sum(int(c[0]) for c in info["costs"].values())
        samples = sum(int(c[1]) for c in info["costs"].values())
        cache.costs[f"spectral-reference:{materials.model}"] = RenderCost(renders, samples, float(info.get("seconds", 0.0)))
    keys = [(s.environment, s.distance_m, s.angle_deg) for s in series]
    described = {"kind": "spectral", "notice": REFERENCE_NOTICE, "settings": asdict(settings), "key": info["key"],
                 "photos": "reference/session.toml", "cached": info["cached"],
                 "design_seed": info["direct"]["design_seed"], "variant": info["direct"]["variant"],
                 "measure_warnings": info["warnings"]}
    return dict(zip(keys, series)), dict(zip(keys, charts)), described


if __name__ == "__main__":
    import sys

    sys.exit(_child_main(sys.argv[1:]))
