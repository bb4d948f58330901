"""Photo sessions: the real measurement of Section 3.3, from a TOML file to Lab and chart tables.

A photo session file lists, for each environment and viewpoint, the photograph of the grass pixel
at each green-grass length, where the colour checker is (four corners, see
:func:`~grasspixel.photos.chart.chart_patches`) and where the pixel is (its crop window). Every key
is validated before any photo is read: an unknown key is an error naming it, a bad value names the
key, the value and what is allowed, a missing photo names the viewpoint, the length and the path.

Example (paths are relative to the session file)::

    [session]
    chart = "spydercheckr24"        # or "colorchecker-classic"
    correction = "plantcv"          # drift correction method (the paper's)

    [[viewpoint]]
    environment = "iso3664"
    distance_m = 1.0
    angle_deg = 0
    pixel_outline = [[1190, 700], [1282, 702], [1283, 772], [1280, 862], [1188, 860], [1187, 770]]   # as seen
    chart_corners = [[402, 1010], [905, 1022], [898, 1361], [396, 1349]]   # in the 0 mm photo
    photos = "iso/d1_t0/len_{length_mm:05.2f}.tif"
    lengths_mm = { start = 0.0, stop = 15.0, step = 0.75 }

    [[viewpoint]]
    environment = "iso3664"
    distance_m = 2.0
    angle_deg = 30
    crop = [1210, 790, 1262, 842]
    chart_corners = [[...], [...], [...], [...]]
      [[viewpoint.photo]]
      length_mm = 0.0
      file = "iso/d2_t30/DSC_0101.NEF"
      [[viewpoint.photo]]
      length_mm = 0.75
      file = "iso/d2_t30/DSC_0102.NEF"
      chart_corners = [[...], [...], [...], [...]]   # the camera moved: this photo's own corners

The measurement (:func:`measure_session`) follows Section 3.3 step by step for each viewpoint:

1. the chart of the reference photo (``reference_length_mm``, default the paper's 0 mm) is measured;
   its patch means are the viewpoint's row block of ``chart.csv`` (linear ACEScg) and the target of
   the drift correction;
2. every photo's chart is measured with its own corners (the viewpoint's unless the photo gives its
   own), and a colour correction (``correction``, PlantCV by default) is fitted from that chart to
   the reference chart, leaving out patches flagged in either (``exclude_flagged``); the reference
   photo itself is not corrected (the fit would be the identity);
3. the corrected photo is cropped to the pixel's window, averaged and converted to L*a*b* by
   :func:`grasspixel.measure.window.image_to_lab`, the very function the renders go through.

The exposure check (:func:`~grasspixel.photos.chart.exposure_check`) runs on every photo's chart,
and on the viewpoint's gray-card photo when one is given (``gray_card``,
:func:`~grasspixel.photos.chart.gray_card_exposure`); its warnings, and those for flagged
reference patches, are collected in :attr:`SessionMeasurement.warnings`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from grasspixel.color import CHART_NAMES, CORRECTION_METHODS, ColorCorrection, fit_correction, get_chart
from grasspixel.errors import ConfigError, DataFileError, InputError
from grasspixel.fileio import read_toml
from grasspixel.validation import check_keys, fail, number, read_lengths_mm, string
from grasspixel.photos.chart import (
    ChartPatches,
    ExposureReport,
    chart_patches,
    exposure_check,
    gray_card_exposure,
)
from grasspixel.measure.crop import MIN_CROP_SIZE
from grasspixel.scene.camera import Viewpoint, read_viewpoint
from grasspixel.photos.images import IMAGE_SUFFIXES, image_full_scale, load_image
from grasspixel.measure.window import check_window, image_to_lab, window_mean
from grasspixel.tables import ChartMeasurement, LabSeries

__all__ = [
    "SESSION_KEYS",
    "VIEWPOINT_KEYS",
    "PHOTO_KEYS",
    "GRAY_CARD_KEYS",
    "GrayCardSpec",
    "PhotoSpec",
    "ViewpointSpec",
    "PhotoSession",
    "DriftSettings",
    "PhotoMeasurement",
    "PhotoViewpoint",
    "SessionMeasurement",
    "load_session",
    "parse_session",
    "measure_photo",
    "measure_viewpoint",
    "measure_session",
    "MIN_FIT_PATCHES",
]

#: Keys of the ``[session]`` table, with their meaning (the reference in docs/photos.md).
SESSION_KEYS = {
    "name": "a label for the session (default: the file name)",
    "chart": "chart type of every viewpoint: " + " or ".join(repr(n) for n in CHART_NAMES)
    + " (default 'spydercheckr24')",
    "correction": "drift-correction method: " + ", ".join(repr(m) for m in CORRECTION_METHODS)
    + " (default 'plantcv', the paper's)",
    "exclude_flagged": "leave patches flagged clipped/dark/nonuniform out of the drift fit (default true)",
    "inset": "fraction of each patch edge trimmed before sampling, in [0, 0.5) (default 0.25)",
    "reference_length_mm": "green length whose photo holds the reference chart (default 0.0)",
    "white_balance": "camera raw only: 'camera' (as shot, default), 'daylight' or [R, G, B, G2]",
}
#: Keys of a ``[[viewpoint]]`` table.
VIEWPOINT_KEYS = {
    "environment": "name of the lighting environment (for example 'iso3664', 'classroom')",
    "distance_m": "horizontal camera distance from the pixel axis in metres, > 0 and <= 100",
    "angle_deg": "camera azimuth in degrees, -360 to 360 (0: across the slits, 90: along them)",
    "chart": "chart type at this viewpoint (default: [session] chart)",
    "chart_corners": "outer corners of the four corner patches in the reference photo, "
    "[[x, y], [x, y], [x, y], [x, y]] top-left, top-right, bottom-right, bottom-left",
    "crop": "the pixel's window [x0, y0, x1, y1] in photo pixels (half-open); or give pixel_outline or "
    "pixel_corners",
    "pixel_outline": "the corners [[x, y], ...] (three or more, in order around it) of the pixel's convex "
    "outline as it is seen, its grass at the longest green included: the crop is the largest centred "
    "square wholly inside it (the renders' default crop, 'pixel')",
    "pixel_corners": "the foundation top's four corners [[x, y], ...] in order around it: the crop is "
    "the largest centred square wholly inside them (the renders' crop 'top')",
    "crop_size": "with pixel_outline or pixel_corners: fraction in [0.1, 1] of that square's side (default 1)",
    "photos": "file-name pattern with {length_mm}, e.g. 'd1/len_{length_mm:05.2f}.tif' "
    "(with lengths_mm; or list [[viewpoint.photo]] tables)",
    "lengths_mm": "lengths for the photos pattern: a list or { start, stop, step }",
    "photo": "one table per photo: length_mm, file, and optionally chart_corners, crop, pixel_outline or "
    "pixel_corners",
    "gray_card": "optional photo of the 18 % gray card for the exposure check: "
    "{ file, window = [x0, y0, x1, y1], reflectance = 0.18 }",
}
#: Keys of a viewpoint's ``gray_card`` table.
GRAY_CARD_KEYS = {
    "file": "photo of the gray card from the camera position, relative to the session file",
    "window": "pixel box [x0, y0, x1, y1] on the card",
    "reflectance": "the card's reflectance (default 0.18)",
}
#: Keys of a ``[[viewpoint.photo]]`` table.
PHOTO_KEYS = {
    "length_mm": "green-grass length in mm, >= 0",
    "file": "the photo (TIFF, EXR, camera raw, JPEG/PNG), relative to the session file",
    "chart_corners": "this photo's chart corners, when the camera moved",
    "crop": "this photo's crop window, when the camera moved",
    "pixel_outline": "this photo's outline of the pixel as seen, when the camera moved",
    "pixel_corners": "this photo's foundation-top corners, when the camera moved",
    "chart": "chart type in this photo; must be the viewpoint's (the drift correction pairs patches)",
}
_TOP_KEYS = {"session": "session settings", "viewpoint": "one table per environment and viewpoint"}

#: Fewest usable patches a drift-correction fit may use (the PlantCV expansion has 9 terms).
MIN_FIT_PATCHES = 12


# --------------------------------------------------------------------------- specifications
@dataclass(frozen=True)
class PhotoSpec:
    """One photograph of the session: its length, file and optional own chart corners and crop."""

    length_mm: float
    path: Path
    chart_corners: tuple[tuple[float, float], ...] | None = None
    crop: tuple[int, int, int, int] | None = None
    key: str = ""


@dataclass(frozen=True)
class GrayCardSpec:
    """A photo of the gray card taken from the viewpoint before the session (Section 3.3)."""

    path: Path
    window: tuple[int, int, int, int]
    reflectance: float = 0.18
    key: str = ""


@dataclass(frozen=True)
class ViewpointSpec:
    """One viewpoint (a :class:`~grasspixel.scene.camera.Viewpoint` with its room, the session's
    ``environment``) with its chart, crop and photos (sorted by length)."""

    viewpoint: Viewpoint
    chart: str
    chart_corners: tuple[tuple[float, float], ...]
    crop: tuple[int, int, int, int]
    photos: tuple[PhotoSpec, ...]
    key: str = ""
    gray_card: GrayCardSpec | None = None

    def describe(self) -> str:
        """``environment, d = 1 m, angle = 30 deg`` for messages."""
        view = self.viewpoint
        return f"{view.room}, d = {view.distance_m:g} m, angle = {view.angle_deg:g} deg"

    def corners_for(self, photo: PhotoSpec) -> tuple[tuple[float, float], ...]:
        """The chart corners that apply to ``photo``."""
        return photo.chart_corners if photo.chart_corners is not None else self.chart_corners

    def crop_for(self, photo: PhotoSpec) -> tuple[int, int, int, int]:
        """The crop window that applies to ``photo``."""
        return photo.crop if photo.crop is not None else self.crop


@dataclass(frozen=True)
class PhotoSession:
    """A validated photo session (see the module docstring for the file format)."""

    name: str
    path: Path | None
    viewpoints: tuple[ViewpointSpec, ...]
    correction: str = "plantcv"
    exclude_flagged: bool = True
    inset: float = 0.25
    reference_length_mm: float = 0.0
    white_balance: str | tuple[float, float, float, float] = "camera"

    @property
    def drift(self) -> DriftSettings:
        """The :class:`DriftSettings` of every photo of the session."""
        return DriftSettings(method=self.correction, exclude_flagged=self.exclude_flagged, inset=self.inset)

    @property
    def photo_count(self) -> int:
        """Number of photographs over all viewpoints."""
        return sum(len(v.photos) for v in self.viewpoints)


# --------------------------------------------------------------------------- validation helpers


def _chart_name(key: str, value: Any) -> str:
    name = string(key, value)
    if name not in CHART_NAMES:
        described = ", ".join(f"{n!r} ({get_chart(n).patch_count} patches)" for n in CHART_NAMES)
        raise fail(key, value, f"one of {described}")
    return name


def _corners(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    ok = isinstance(value, list) and len(value) == 4 and all(
        isinstance(p, list) and len(p) == 2 for p in value
    )
    if not ok:
        raise fail(
            key, value, "four [x, y] points: top-left, top-right, bottom-right, bottom-left "
            "outer corners of the corner patches"
        )
    return tuple(
        (number(f"{key}[{i}][0]", p[0], 0.0), number(f"{key}[{i}][1]", p[1], 0.0))
        for i, p in enumerate(value)
    )


def _crop(key: str, value: Any) -> tuple[int, int, int, int]:
    allowed = "[x0, y0, x1, y1] whole pixels with 0 <= x0 < x1 and 0 <= y0 < y1"
    if not isinstance(value, list) or len(value) != 4:
        raise fail(key, value, allowed)
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value):
        raise fail(key, value, allowed)
    if any(float(v) != int(v) for v in value):
        raise fail(key, value, allowed)
    x0, y0, x1, y1 = (int(v) for v in value)
    if not (0 <= x0 < x1 and 0 <= y0 < y1):
        raise fail(key, value, allowed)
    return (x0, y0, x1, y1)


def _outline(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not (isinstance(value, list) and len(value) >= 3 and all(isinstance(p, list) and len(p) == 2 for p in value)):
        raise fail(key, value, "three or more [x, y] points in order around the pixel as it is seen")
    return tuple((number(f"{key}[{i}][0]", p[0], 0.0), number(f"{key}[{i}][1]", p[1], 0.0)) for i, p in enumerate(value))


#: The ways a table gives its crop, exclusive: an explicit window or an outline the square is centred in.
_CROP_KEYS = ("crop", "pixel_outline", "pixel_corners")


def _crop_or_corners(key: str, table: Any, size: float, required: bool) -> tuple[int, int, int, int] | None:
    """The crop of a table: its ``crop`` window, or the centred square inside its ``pixel_outline``
    (the pixel as seen) or its ``pixel_corners`` (the foundation top)."""
    from grasspixel.measure.crop import centred_square

    given = [name for name in _CROP_KEYS if name in table]
    if len(given) > 1:
        raise ConfigError(f"{key}: give one of {', '.join(_CROP_KEYS)}, not {' and '.join(given)}")
    if "crop" in table:
        return _crop(f"{key}.crop", table["crop"])
    for name, parse in (("pixel_outline", _outline), ("pixel_corners", _corners)):
        if name in table:
            corners = parse(f"{key}.{name}", table[name])
            try:
                return centred_square(corners, size, name=f"{key}.{name}")
            except InputError as error:
                raise ConfigError(str(error)) from None
    if required:
        raise ConfigError(f"{key}.crop: missing; expected {VIEWPOINT_KEYS['crop']}")
    return None


def _lengths(key: str, value: Any) -> tuple[float, ...]:
    """``lengths_mm`` of a session: a list or ``{ start, stop, step }``, by the one lengths reader
    (:func:`grasspixel.validation.read_lengths_mm`: the step divides the range, every length within
    the length rule), as ``--lengths-mm`` and an experiment's ``[lengths]``."""
    return read_lengths_mm(value, key, ConfigError)


def _photo_file(key: str, value: Any, base: Path) -> Path:
    name = string(key, value)
    path = Path(name)
    path = path if path.is_absolute() else base / path
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise fail(
            key, value, "an image file: .tif/.tiff, .exr, .jpg/.jpeg/.png or camera raw "
            "(.nef, .cr2, .dng, ...)"
        )
    return path


def _white_balance(key: str, value: Any) -> str | tuple[float, float, float, float]:
    if isinstance(value, str):
        return string(key, value, ("camera", "daylight"))
    if isinstance(value, list) and len(value) == 4:
        numbers = tuple(number(f"{key}[{i}]", v, 0.0, low_open=True) for i, v in enumerate(value))
        return numbers  # type: ignore[return-value]
    raise fail(key, value, "'camera', 'daylight' or four positive multipliers [R, G, B, G2]")


# --------------------------------------------------------------------------- parsing
def parse_session(
    data: Mapping[str, Any], base_dir: str | os.PathLike = ".", default_name: str = "session",
    check_files: bool = True,
) -> PhotoSession:
    """Validate a parsed session document and build a :class:`PhotoSession`.

    Parameters
    ----------
    data
        The document (``tomllib.loads`` output).
    base_dir
        Folder that relative photo paths start from (the session file's).
    default_name
        Session name when ``[session] name`` is absent.
    check_files
        Check that every photo file exists (a missing photo is a :class:`DataFileError`).

    Raises
    ------
    ConfigError
        Unknown key, bad value, duplicate viewpoint or length, no reference photo.
    DataFileError
        A photo file that does not exist.

    Examples
    --------
    >>> doc = {"viewpoint": [{"environment": "room", "distance_m": 1, "angle_deg": 0,
    ...        "crop": [10, 10, 20, 20], "chart_corners": [[0, 0], [9, 0], [9, 6], [0, 6]],
    ...        "photos": "{length_mm:.2f}.tif", "lengths_mm": [0, 7.5, 15]}]}
    >>> session = parse_session(doc, check_files=False)
    >>> [p.path.name for p in session.viewpoints[0].photos]
    ['0.00.tif', '7.50.tif', '15.00.tif']
    >>> parse_session({"viewpoint": [], "extra": 1})
    Traceback (most recent call last):
    ...
    grasspixel.errors.ConfigError: extra: unknown key; allowed keys at the top level: session, viewpoint
    """
    base = Path(base_dir)
    if not isinstance(data, Mapping):
        raise fail("(document)", data, "a TOML table")
    for name in data:
        if name not in _TOP_KEYS:
            raise ConfigError(f"{name}: unknown key; allowed keys at the top level: " + ", ".join(_TOP_KEYS))
    settings = _parse_session_table(data.get("session", {}), default_name)
    chart, reference = settings.pop("chart"), settings["reference_length_mm"]

    viewpoints_data = data.get("viewpoint")
    if not isinstance(viewpoints_data, list) or not viewpoints_data:
        raise ConfigError(
            "viewpoint: missing; expected at least one [[viewpoint]] table with environment, "
            "distance_m, angle_deg, crop, chart_corners and its photos"
        )
    viewpoints = []
    seen: dict[tuple[str, float, float], str] = {}
    for index, table in enumerate(viewpoints_data):
        viewpoint = _parse_viewpoint(f"viewpoint[{index}]", table, base, chart, reference, check_files)
        identity = viewpoint.viewpoint.key
        if identity in seen:
            raise ConfigError(
                f"{viewpoint.key}: viewpoint ({viewpoint.describe()}) already given as {seen[identity]}; "
                "expected each environment and viewpoint once"
            )
        seen[identity] = viewpoint.key
        viewpoints.append(viewpoint)
    return PhotoSession(path=None, viewpoints=tuple(viewpoints), **settings)


def _parse_session_table(table: Any, default_name: str) -> dict[str, Any]:
    """The ``[session]`` table: :class:`PhotoSession`'s settings and the default ``chart``."""
    settings = check_keys("session", table, SESSION_KEYS)
    exclude_flagged = settings.get("exclude_flagged", True)
    if not isinstance(exclude_flagged, bool):
        raise fail("session.exclude_flagged", exclude_flagged, "true or false")
    inset = number("session.inset", settings.get("inset", 0.25), 0.0)
    if not inset < 0.5:
        raise fail("session.inset", settings["inset"], "a fraction in [0, 0.5)")
    return {
        "name": string("session.name", settings.get("name", default_name)),
        "chart": _chart_name("session.chart", settings.get("chart", "spydercheckr24")),
        "correction": string("session.correction", settings.get("correction", "plantcv"), tuple(CORRECTION_METHODS)),
        "exclude_flagged": exclude_flagged,
        "inset": inset,
        "reference_length_mm": number("session.reference_length_mm", settings.get("reference_length_mm", 0.0), 0.0),
        "white_balance": _white_balance("session.white_balance", settings.get("white_balance", "camera")),
    }


def _parse_viewpoint(
    key: str, table: Any, base: Path, default_chart: str, reference: float, check_files: bool
) -> ViewpointSpec:
    table = check_keys(key, table, VIEWPOINT_KEYS)
    for required in ("environment", "distance_m", "angle_deg", "chart_corners"):
        if required not in table:
            raise ConfigError(f"{key}.{required}: missing; expected {VIEWPOINT_KEYS[required]}")
    size = number(f"{key}.crop_size", table.get("crop_size", 1.0), MIN_CROP_SIZE, 1.0)
    # the one reader of viewpoints, by the rules of distance, angle and room (grasspixel.validation.RULES)
    viewpoint = read_viewpoint({"distance_m": table["distance_m"], "angle_deg": table["angle_deg"],
                                "room": table["environment"]}, key, ConfigError,
                               names={"room": f"{key}.environment"})
    chart = _chart_name(f"{key}.chart", table.get("chart", default_chart))
    corners = _corners(f"{key}.chart_corners", table["chart_corners"])
    crop = _crop_or_corners(key, table, size, required=True)
    has_pattern, has_list = "photos" in table, "photo" in table
    if has_pattern == has_list:
        raise ConfigError(
            f"{key}: give the photos either as a pattern (photos = '...{{length_mm}}...' with "
            "lengths_mm) or as [[viewpoint.photo]] tables, "
            + ("not both" if has_pattern else "found neither")
        )
    photos = _pattern_photos(key, table, base) if has_pattern else _listed_photos(key, table, base, chart, size)
    photos.sort(key=lambda p: p.length_mm)
    _check_photo_lengths(key, [p.length_mm for p in photos], reference)
    gray_card = _parse_gray_card(f"{key}.gray_card", table["gray_card"], base) if "gray_card" in table else None
    spec = ViewpointSpec(
        viewpoint=viewpoint, chart=chart,
        chart_corners=corners, crop=crop, photos=tuple(photos), key=key, gray_card=gray_card,
    )
    if check_files:
        _check_photo_files(spec)
    return spec


def _check_pattern(key: str, pattern: str) -> str:
    """A photo-name pattern whose fields are all the plain ``{length_mm}`` (with a format spec).

    ``str.format`` evaluates attribute access and indexing in its fields
    (``{length_mm.__class__}``); a session file is data, so a field is a name and nothing more.

    Examples
    --------
    >>> _check_pattern("viewpoint[0].photos", "d1/len_{length_mm:05.2f}.tif")
    'd1/len_{length_mm:05.2f}.tif'
    >>> _check_pattern("viewpoint[0].photos", "{length_mm.__class__}.tif")
    Traceback (most recent call last):
    ...
    grasspixel.errors.ConfigError: viewpoint[0].photos: '{length_mm.__class__}.tif' is not allowed; expected a pattern whose only field is {length_mm}, with an optional format spec (e.g. 'len_{length_mm:05.2f}.tif'), not '{length_mm.__class__}'
    """
    import string as strings

    try:
        fields = [(name, conversion, spec) for _, name, spec, conversion in strings.Formatter().parse(pattern)
                  if name is not None]
    except ValueError as error:
        raise fail(key, pattern, f"a str.format pattern with only {{length_mm}} ({error})") from None
    if not fields:
        raise fail(key, pattern, "a pattern containing {length_mm} (e.g. 'len_{length_mm:05.2f}.tif')")
    for name, conversion, spec in fields:
        if name != "length_mm" or conversion is not None or "{" in (spec or ""):
            shown = "{" + name + (f"!{conversion}" if conversion else "") + (f":{spec}" if spec else "") + "}"
            raise fail(key, pattern, "a pattern whose only field is {length_mm}, with an optional format spec "
                                     f"(e.g. 'len_{{length_mm:05.2f}}.tif'), not {shown!r}")
    return pattern


def _pattern_photos(key: str, table: Mapping[str, Any], base: Path) -> list[PhotoSpec]:
    """The photos of ``photos = 'pattern'`` with ``lengths_mm``."""
    if "lengths_mm" not in table:
        raise ConfigError(f"{key}.lengths_mm: missing; the photos pattern needs the lengths")
    pattern = _check_pattern(f"{key}.photos", string(f"{key}.photos", table["photos"]))
    photos = []
    for length in _lengths(f"{key}.lengths_mm", table["lengths_mm"]):
        try:
            name = pattern.format(length_mm=length)
        except (ValueError, KeyError, IndexError) as error:
            raise fail(f"{key}.photos", pattern, f"a str.format pattern with only {{length_mm}} ({error})") from None
        photos.append(PhotoSpec(length, _photo_file(f"{key}.photos", name, base), key=f"{key}.photos[{length:g} mm]"))
    return photos


def _listed_photos(key: str, table: Mapping[str, Any], base: Path, chart: str, size: float) -> list[PhotoSpec]:
    """The photos of ``[[viewpoint.photo]]`` tables."""
    if "lengths_mm" in table:
        raise ConfigError(f"{key}.lengths_mm: only used with a photos pattern; give length_mm in each [[viewpoint.photo]]")
    entries = table["photo"]
    if not isinstance(entries, list) or not entries:
        raise fail(f"{key}.photo", entries, "one or more [[viewpoint.photo]] tables")
    photos = []
    for i, entry in enumerate(entries):
        pkey = f"{key}.photo[{i}]"
        entry = check_keys(pkey, entry, PHOTO_KEYS)
        for required in ("length_mm", "file"):
            if required not in entry:
                raise ConfigError(f"{pkey}.{required}: missing; expected {PHOTO_KEYS[required]}")
        if "chart" in entry:
            photo_chart = _chart_name(f"{pkey}.chart", entry["chart"])
            if photo_chart != chart:
                raise ConfigError(
                    f"{pkey}.chart: {photo_chart!r} ({get_chart(photo_chart).patch_count} patches, "
                    f"{get_chart(photo_chart).title}) does not match the viewpoint's chart "
                    f"{chart!r} ({get_chart(chart).title}); the drift correction pairs each "
                    "patch with the same patch of the reference photo"
                )
        photos.append(
            PhotoSpec(
                length_mm=number(f"{pkey}.length_mm", entry["length_mm"], 0.0),
                path=_photo_file(f"{pkey}.file", entry["file"], base),
                chart_corners=_corners(f"{pkey}.chart_corners", entry["chart_corners"])
                if "chart_corners" in entry else None,
                crop=_crop_or_corners(pkey, entry, size, required=False),
                key=pkey,
            )
        )
    return photos


def _check_photo_lengths(key: str, lengths: Sequence[float], reference: float) -> None:
    """One photo per length (sorted), one of them at the reference length."""
    for a, b in zip(lengths, lengths[1:]):
        if a == b:
            raise ConfigError(f"{key}: length {a:g} mm has more than one photo; expected one photo per length")
    if not any(math.isclose(length, reference, abs_tol=1e-9) for length in lengths):
        raise ConfigError(
            f"{key}: no photo at the reference length {reference:g} mm (the drift correction's "
            f"chart); lengths given: {', '.join(f'{v:g}' for v in lengths)} mm"
        )


def _parse_gray_card(gkey: str, table: Any, base: Path) -> GrayCardSpec:
    card = check_keys(gkey, table, GRAY_CARD_KEYS)
    for required in ("file", "window"):
        if required not in card:
            raise ConfigError(f"{gkey}.{required}: missing; expected {GRAY_CARD_KEYS[required]}")
    reflectance = number(f"{gkey}.reflectance", card.get("reflectance", 0.18), 0.0, low_open=True)
    if not reflectance < 1.0:
        raise fail(f"{gkey}.reflectance", card["reflectance"], "a reflectance in (0, 1)")
    return GrayCardSpec(
        path=_photo_file(f"{gkey}.file", card["file"], base),
        window=_crop(f"{gkey}.window", card["window"]),
        reflectance=reflectance,
        key=gkey,
    )


def _check_photo_files(spec: ViewpointSpec) -> None:
    """Every photo (and the gray card) of ``spec`` exists (a missing one is a :class:`DataFileError`)."""
    gray_card = spec.gray_card
    if gray_card is not None and not gray_card.path.is_file():
        raise DataFileError(
            f"{gray_card.key}.file: the gray-card photo of viewpoint ({spec.describe()}) is "
            f"missing: {gray_card.path}"
        )
    for photo in spec.photos:
        if not photo.path.is_file():
            raise DataFileError(
                f"{photo.key}: the photo for {photo.length_mm:g} mm at viewpoint "
                f"({spec.describe()}) is missing: {photo.path}"
            )


def load_session(path: str | os.PathLike) -> PhotoSession:
    """Read and validate a photo session file; errors name the file, the key and the value.

    Photo paths are relative to the session file's folder. Every photo must exist.
    """
    file = Path(path)
    data = read_toml(file, "photo session file")
    try:
        session = parse_session(data, file.resolve().parent, default_name=file.stem)
    except ConfigError as error:
        raise ConfigError(f"{file}: {error}") from None
    except DataFileError as error:
        raise DataFileError(f"{file}: {error}") from None
    return dataclasses.replace(session, path=file)


# --------------------------------------------------------------------------- measuring
@dataclass(frozen=True, eq=False)
class PhotoMeasurement:
    """What was measured in one photograph.

    Attributes
    ----------
    length_mm, path
        The photo.
    lab
        L*a*b* (D50) of the corrected crop mean, (3,).
    rgb
        Corrected crop mean, linear ACEScg, (3,).
    patches
        The photo's chart patches (uncorrected).
    correction
        The drift correction to the reference chart (None for the reference photo).
    excluded
        (24,) mask of patches left out of the drift fit.
    drift_delta_e
        Mean in-sample dE00 of the drift fit over the used patches (0 for the reference photo).
    exposure
        The gray-patch exposure report.
    crop
        The crop window used.
    """

    length_mm: float
    path: Path
    lab: NDArray[np.float64]
    rgb: NDArray[np.float64]
    patches: ChartPatches
    correction: ColorCorrection | None
    excluded: NDArray[np.bool_]
    drift_delta_e: float
    exposure: ExposureReport
    crop: tuple[int, int, int, int]


@dataclass(frozen=True)
class DriftSettings:
    """How a photo's chart is read and its drift to the reference photo corrected.

    Parameters
    ----------
    method
        Correction method of :func:`~grasspixel.color.fit_correction` (``plantcv``: the paper's).
    exclude_flagged
        Leave patches flagged in a photo's chart or in the reference's out of the fit.
    inset
        Patch inset (fraction of a patch's side left out at each edge).
    """

    method: str = "plantcv"
    exclude_flagged: bool = True
    inset: float = 0.25


def measure_photo(
    image: NDArray,
    corners: Sequence[Sequence[float]],
    crop: Sequence[int],
    chart: str = "spydercheckr24",
    reference: ChartPatches | None = None,
    drift: DriftSettings = DriftSettings(),
    length_mm: float = 0.0,
    path: str | os.PathLike = "",
    full_scale: float = 1.0,
) -> PhotoMeasurement:
    """Measure one linear ACEScg photo: chart, drift correction to ``reference``, crop Lab.

    Parameters
    ----------
    image
        (h, w, 3) linear ACEScg.
    corners
        Chart corners in this photo (see :func:`~grasspixel.photos.chart.chart_patches`).
    crop
        The pixel's window ``(x0, y0, x1, y1)``.
    chart
        Chart type.
    reference
        The reference photo's chart; None: this photo is the reference (no correction).
    drift
        :class:`DriftSettings`: the correction method, whether flagged patches are left out, the
        patch inset.
    length_mm, path
        Recorded in the result and used in messages.
    full_scale
        The linear value of the image encoding's top code (:func:`~grasspixel.photos.images.image_full_scale`);
        patches are flagged clipped at 0.98 of it (never for ``inf``, float images).

    Returns
    -------
    PhotoMeasurement

    Examples
    --------
    >>> image = np.full((60, 90, 3), 0.18, dtype=np.float32)
    >>> m = measure_photo(image, [(5, 5), (85, 5), (85, 55), (5, 55)], (40, 20, 50, 30))
    >>> m.lab.round(2).tolist(), m.correction is None
    ([49.5, 0.0, -0.0], True)
    """
    label = f"{path}" if path else "image"
    try:
        patches = chart_patches(image, corners, chart=chart, inset=drift.inset, clip_level=0.98 * full_scale)
    except InputError as error:
        raise InputError(f"{label}: {error}") from None
    try:
        window = check_window(crop, np.shape(image), name="crop")
    except InputError as error:
        raise InputError(f"{label}: {error}") from None
    excluded, correction, drift_delta_e = _drift_correction(patches, reference, drift, label)
    lab = image_to_lab(image, correction, window)
    crop_pixels = np.asarray(image)[window[1]:window[3], window[0]:window[2]]
    rgb = window_mean(correction.apply(crop_pixels) if correction is not None else crop_pixels)
    return PhotoMeasurement(
        length_mm=float(length_mm),
        path=Path(path),
        lab=lab,
        rgb=rgb,
        patches=patches,
        correction=correction,
        excluded=excluded,
        drift_delta_e=drift_delta_e,
        exposure=exposure_check(patches),
        crop=window,
    )


def _drift_correction(patches: ChartPatches, reference: ChartPatches | None, drift: DriftSettings,
                      label: str) -> tuple[NDArray[np.bool_], ColorCorrection | None, float]:
    """The patches left out, the correction of ``patches`` to ``reference`` and its mean in-sample dE00."""
    n = patches.chart.patch_count
    excluded = np.zeros(n, dtype=bool)
    if reference is None:
        return excluded, None, 0.0
    if reference.chart.name != patches.chart.name or reference.means.shape != patches.means.shape:
        raise InputError(
            f"{label}: chart {patches.chart.name!r} ({n} patches) does not match the reference "
            f"chart {reference.chart.name!r} ({reference.chart.patch_count} patches)"
        )
    if drift.exclude_flagged:
        excluded = patches.flagged | reference.flagged
    used = int(n - excluded.sum())
    if used < MIN_FIT_PATCHES:
        flagged = {**reference.flagged_ids(), **patches.flagged_ids()}
        raise InputError(
            f"{label}: only {used} usable chart patches for the drift correction (at least "
            f"{MIN_FIT_PATCHES} needed); flagged: "
            + ", ".join(f"{k} {'/'.join(v)}" for k, v in flagged.items())
            + " (check the chart corners and the exposure, or set exclude_flagged = false)"
        )
    correction = fit_correction(patches.means, reference.means, method=drift.method, exclude=excluded)
    return excluded, correction, float(np.mean(correction.residual_delta_e[~excluded]))


@dataclass(frozen=True, eq=False)
class PhotoViewpoint:
    """The measured photos of one viewpoint and the two table entries they give."""

    spec: ViewpointSpec
    photos: tuple[PhotoMeasurement, ...]
    reference: PhotoMeasurement
    gray_card: ExposureReport | None = None

    @property
    def lab_series(self) -> LabSeries:
        """The Lab table entry (one row per length)."""
        return LabSeries(
            *self.spec.viewpoint.key,
            np.array([p.length_mm for p in self.photos]), np.array([p.lab for p in self.photos]),
        )

    @property
    def chart(self) -> ChartMeasurement:
        """The reference chart table entry: the reference photo's patch means, linear ACEScg."""
        patches = self.reference.patches
        return ChartMeasurement(
            *self.spec.viewpoint.key,
            patches.chart.patch_ids, patches.means,
        )


@dataclass(frozen=True, eq=False)
class SessionMeasurement:
    """Every viewpoint of a session, with the warnings the measurement raised."""

    session: PhotoSession
    viewpoints: tuple[PhotoViewpoint, ...]
    warnings: tuple[str, ...] = field(default=())

    def lab_series(self) -> list[LabSeries]:
        """All Lab series, in session order."""
        return [v.lab_series for v in self.viewpoints]

    def charts(self) -> list[ChartMeasurement]:
        """All reference charts, in session order."""
        return [v.chart for v in self.viewpoints]


def _load(session: PhotoSession, photo: PhotoSpec) -> NDArray[np.float32]:
    # JPEG/PNG are linear sRGB after decoding; Lab is computed from ACEScg, so convert them.
    return load_image(photo.path, to_acescg=True, white_balance=session.white_balance)


def measure_viewpoint(
    session: PhotoSession,
    spec: ViewpointSpec,
    on_photo: Callable[[PhotoSpec, NDArray[np.float32], PhotoMeasurement], None] | None = None,
) -> tuple[PhotoViewpoint, list[str]]:
    """Measure one viewpoint (Section 3.3): reference chart first, then every photo corrected to it.

    Parameters
    ----------
    session
        The session (settings).
    spec
        The viewpoint.
    on_photo
        Called after each photo with its spec, image and measurement (progress, thumbnails).

    Returns
    -------
    tuple
        The :class:`PhotoViewpoint` and a list of warning lines.
    """
    warnings: list[str] = []
    prefix = f"{session.path}: " if session.path is not None else ""
    reference_spec = next(
        p for p in spec.photos if math.isclose(p.length_mm, session.reference_length_mm, abs_tol=1e-9)
    )

    def run(photo: PhotoSpec, reference: ChartPatches | None) -> PhotoMeasurement:
        try:
            image = _load(session, photo)
        except DataFileError as error:
            raise DataFileError(f"{prefix}{photo.key} ({spec.describe()}, {photo.length_mm:g} mm): {error}") from None
        try:
            measured = measure_photo(
                image, spec.corners_for(photo), spec.crop_for(photo), chart=spec.chart,
                reference=reference, drift=session.drift, length_mm=photo.length_mm, path=photo.path, full_scale=image_full_scale(photo.path),
            )
        except InputError as error:
            text = str(error)
            if ": corners:" in text:
                where = f"{photo.key if photo.chart_corners is not None else spec.key}.chart_corners"
            elif ": crop:" in text:
                where = f"{photo.key if photo.crop is not None else spec.key}.crop"
            else:
                where = photo.key
            raise InputError(f"{prefix}{where} ({spec.describe()}, {photo.length_mm:g} mm): {text}") from None
        if measured.exposure.status != "ok":
            warnings.append(f"{photo.path} ({spec.describe()}, {photo.length_mm:g} mm): {measured.exposure.message}")
        if on_photo is not None:
            on_photo(photo, image, measured)
        return measured

    gray_card = None
    if spec.gray_card is not None:
        card = spec.gray_card
        try:
            image = load_image(card.path, to_acescg=True, white_balance=session.white_balance)
            gray_card = gray_card_exposure(image, check_window(card.window, image.shape, "window"),
                                           card.reflectance)
        except (DataFileError, InputError) as error:
            raise type(error)(f"{prefix}{card.key} ({spec.describe()}): {error}") from None
        if gray_card.status != "ok":
            warnings.append(f"{card.path} ({spec.describe()}): {gray_card.message}")
    reference = run(reference_spec, None)
    flagged = reference.patches.flagged_ids()
    if flagged:
        warnings.append(
            f"{reference_spec.path} ({spec.describe()}): reference chart patches flagged "
            + ", ".join(f"{k} {'/'.join(v)}" for k, v in flagged.items())
            + (" (left out of the drift correction)" if session.exclude_flagged else "")
        )
    results = []
    for photo in spec.photos:
        results.append(reference if photo is reference_spec else run(photo, reference.patches))
    measured = PhotoViewpoint(spec=spec, photos=tuple(results), reference=reference, gray_card=gray_card)
    return measured, warnings


def measure_session(
    session: PhotoSession,
    on_photo: Callable[[ViewpointSpec, PhotoSpec, NDArray[np.float32], PhotoMeasurement], None] | None = None,
) -> SessionMeasurement:
    """Measure every viewpoint of a session; nothing is written (see ``grasspixel measure``).

    Parameters
    ----------
    session
        A validated :class:`PhotoSession`.
    on_photo
        Called after each photo with its viewpoint, spec, image and measurement.

    Returns
    -------
    SessionMeasurement
    """
    viewpoints = []
    warnings: list[str] = []
    first: dict[int, tuple[PhotoSpec, tuple[int, ...]]] = {}  # by viewpoint

    def same_size(spec: ViewpointSpec, photo: PhotoSpec, image: NDArray[np.float32]) -> None:
        # A viewpoint's crop and chart corners are photo pixels shared by its photos: a photo of
        # another size is another camera, crop or resize, and its windows would be misplaced.
        # (Viewpoints may differ: each has its own crop and corners.)
        size = tuple(image.shape[:2])
        other, expected = first.setdefault(id(spec), (photo, size))
        if size != expected:
            prefix = f"{session.path}: " if session.path is not None else ""
            raise InputError(f"{prefix}{photo.key} ({spec.describe()}, {photo.length_mm:g} mm): {photo.path} is "
                             f"{size[1]} x {size[0]} px, but {other.path} is {expected[1]} x {expected[0]} px; "
                             "every photo of a viewpoint must have the same size")

    def callback(spec: ViewpointSpec, photo: PhotoSpec, image: NDArray[np.float32], measured: PhotoMeasurement):
        same_size(spec, photo, image)
        if on_photo is not None:
            on_photo(spec, photo, image, measured)

    for spec in session.viewpoints:
        measured, notes = measure_viewpoint(session, spec, lambda p, img, m, s=spec: callback(s, p, img, m))
        viewpoints.append(measured)
        warnings.extend(notes)
    return SessionMeasurement(session=session, viewpoints=tuple(viewpoints), warnings=tuple(warnings))
