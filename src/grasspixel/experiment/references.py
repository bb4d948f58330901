"""The reference methods: where the measurements a run compares with come from (step 1).

:data:`REFERENCE_METHODS` is the only list of them: ``"measurements"`` (the Lab and chart tables of
real photographs), ``"rgb"`` (the twin's own renders with hidden materials and camera
perturbations, a *synthetic* reference) and ``"spectral"`` (simulated spectral photographs,
:mod:`grasspixel.reference`). :func:`prediction_target` is the target of a run without a reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from grasspixel.errors import ConfigError
from grasspixel.experiment.config import ExperimentConfig
from grasspixel.experiment.records import Reference, RunState
from grasspixel.scene.camera import Viewpoint

__all__ = [
    "CLIENT_REFERENCE_METHODS",
    "REFERENCE_METHODS",
    "reference_method",
    "REFERENCE_DESCRIPTIONS",
    "synthetic_reference_keys",
    "reference_record",
    "reference_from_measurements",
    "reference_from_twin",
    "reference_from_spectral_photographs",
    "PendingReference",
    "settle_reference",
    "camera_perturbation",
    "prediction_target",
    "reference_labs_at",
]


def camera_perturbation(spec: Any) -> Any:
    """The :class:`grasspixel.calibrate.twin.CameraPerturbation` of a synthetic reference's settings;
    the noise floor is a twentieth of the relative noise (a dark-signal level well below it)."""
    from grasspixel.calibrate.twin import CameraPerturbation

    return CameraPerturbation(exposure_gain=spec.exposure, white_balance_gains=spec.white_balance,
                              noise_relative=spec.noise, noise_floor=spec.noise / 20.0)


def reference_from_measurements(state: RunState) -> Reference:
    """The Lab and chart tables of ``[measurements]``, checked to hold every viewpoint and length."""
    from grasspixel.tables import read_chart_table, read_lab_table

    config = state.config
    series = {s.key: s for s in read_lab_table(config.measurements_lab)}
    charts = {c.key: c for c in read_chart_table(config.measurements_chart)}
    reference = Reference()
    for view in state.views:
        for name, table, path in (("Lab", series, config.measurements_lab),
                                  ("chart", charts, config.measurements_chart)):
            if view.key not in table:
                raise ConfigError(
                    f"measurements: the {name} table {str(path)!r} has no rows for environment "
                    f"{view.room!r} at d={view.distance_m:g} m, theta={view.angle_deg:g} deg; "
                    f"it has: " + ", ".join(f"{k[0]} d={k[1]:g} theta={k[2]:g}" for k in sorted(table))
                )
        measured = series[view.key]
        missing = [v for v in config.lengths_mm if not np.any(np.isclose(measured.lengths_mm, v, atol=1e-6))]
        if missing:
            raise ConfigError(
                f"measurements.lab: {view.room} d={view.distance_m:g} m theta={view.angle_deg:g} deg "
                f"lacks the lengths {', '.join(f'{v:g}' for v in missing)} mm of [lengths]"
            )
        reference.series[view.key] = measured
        reference.charts[view.key] = charts[view.key]
    return reference


def reference_from_twin(state: RunState) -> Reference:
    """Synthetic measurements: the simulator renders each viewpoint with the hidden materials of
    ``[synthetic_reference]`` and perturbs the images as a camera would."""
    from grasspixel.calibrate.twin import describe_perturbation, make_twin_reference

    spec = state.config.synthetic_reference
    perturbation = camera_perturbation(spec)
    reference = Reference(settings={
        "kind": "rgb",
        "hidden_yellow": list(spec.yellow),
        "hidden_green": list(spec.green),
        "perturbation": describe_perturbation(perturbation),
        "seed": spec.seed,
    })
    for view in state.views:
        state.progress.describe(f"reference  {view.label}")
        series, charts = make_twin_reference(
            state.environments[view.room],
            [Viewpoint(view.distance_m, view.angle_deg, height_m=state.simulator.height_m)], spec.yellow, spec.green,
            state.lengths_mm, perturbation, seed=spec.seed, environment_name=view.room,
            **state.simulator.twin_options())
        reference.series[view.key], reference.charts[view.key] = series[0], charts[0]
    return reference


def reference_from_spectral_photographs(state: RunState) -> Reference:
    """Synthetic measurements that differ from the twin as real photographs do: spectral transport,
    LED and chart spectra, a camera's sensitivities, noise and raw development
    (:mod:`grasspixel.reference`), measured like real photos. The photographs and their session
    file go to the results directory's ``reference/``.

    The photographs are made in a process of their own, one viewpoint after the other, while this
    one goes on: the reference comes back at once, its viewpoints' values arrive as each is measured
    (:class:`PendingReference`; reading one waits for it), so the twin calibrates and sweeps one
    viewpoint while the next is photographed. Its ``settings`` are set by
    :func:`settle_reference`, which waits for the whole set. Each render has its own seed and the
    same Dr.Jit thread count as before, so the numbers are those of one step after the other.
    """
    import tempfile

    from grasspixel.reference.photograph import experiment_reference

    state.progress.describe(f"reference  spectral photographs of {len(state.views)} viewpoints")
    # Written beside the run, copied into its staged results directory with the other files.
    scratch = Path(tempfile.mkdtemp(prefix="grasspixel-reference-"))
    pending = PendingReference([v.key for v in state.views], lambda on_view: experiment_reference(
        state.config, state.views, state.environments, state.design, state.cache, scratch, state.progress.advance,
        on_view=on_view))
    return Reference(pending.view_values("series"), pending.view_values("charts"), files=scratch / "reference")


class PendingReference:
    """A reference being made on a thread of its own: each viewpoint's values as soon as they are
    measured, the whole set's description at the end.

    ``make(on_view)`` makes the reference, calling ``on_view(key, series, chart)`` per viewpoint,
    and returns ``(series by key, charts by key, settings)``; it runs on a daemon thread started
    here. An error it raises is raised again wherever a value or the settings are waited for.
    """

    def __init__(self, keys: Sequence[Any], make: Callable[[Callable[..., None]], tuple[dict, dict, dict]]) -> None:
        import threading

        self.keys = list(keys)
        self.values: dict[str, dict[Any, Any]] = {"series": {}, "charts": {}}
        self.settings: dict[str, Any] | None = None
        self.error: BaseException | None = None
        self.done = False
        self._condition = threading.Condition()
        self._thread = threading.Thread(target=self._run, args=(make,), name="grasspixel-reference", daemon=True)
        self._thread.start()

    def _run(self, make: Callable[[Callable[..., None]], tuple[dict, dict, dict]]) -> None:
        try:
            series, charts, settings = make(self._arrived)
        except BaseException as error:  # raised again in the thread that waits
            with self._condition:
                self.error, self.done = error, True
                self._condition.notify_all()
            return
        with self._condition:
            self.values["series"].update(series)
            self.values["charts"].update(charts)
            self.settings, self.done = settings, True
            self._condition.notify_all()

    def _arrived(self, key: Any, series: Any, chart: Any) -> None:
        with self._condition:
            self.values["series"][key] = series
            self.values["charts"][key] = chart
            self._condition.notify_all()

    def wait(self, key: Any = None) -> None:
        """Until viewpoint ``key`` is measured (None: until the whole reference is done)."""
        with self._condition:
            while not (self.done or (key is not None and key in self.values["series"])):
                self._condition.wait(0.5)  # a timeout keeps Ctrl-C in the waiting thread prompt
            if self.error is not None:
                raise self.error

    def view_values(self, name: str) -> "PendingValues":
        """The ``series`` or ``charts`` by viewpoint, as a mapping that waits for each value."""
        return PendingValues(self, name)


class PendingValues(dict):
    """A reference's values by viewpoint while they are being made: the keys are known (and
    ``in``, ``len`` and iteration answer at once); reading a value waits for it. A ``dict`` that
    holds the values that have arrived, so that code that copies it after
    :func:`settle_reference` sees all of them."""

    def __init__(self, pending: PendingReference, name: str) -> None:
        super().__init__()
        self.pending, self.name = pending, name

    def __getitem__(self, key: Any) -> Any:
        if not dict.__contains__(self, key):
            self.pending.wait(key)
            with self.pending._condition:
                dict.update(self, self.pending.values[self.name])
        return dict.__getitem__(self, key)

    def get(self, key: Any, default: Any = None) -> Any:
        return self[key] if key in self else default

    def __contains__(self, key: Any) -> bool:
        return key in self.pending.keys or dict.__contains__(self, key)

    def __iter__(self):
        return iter(self.pending.keys)

    def __len__(self) -> int:
        return len(self.pending.keys)

    def keys(self):  # type: ignore[override]
        return list(self.pending.keys)

    def items(self):  # type: ignore[override]
        return [(k, self[k]) for k in self.pending.keys]

    def values(self):  # type: ignore[override]
        return [self[k] for k in self.pending.keys]


def settle_reference(reference: Reference) -> Reference:
    """Wait for a reference being made (:class:`PendingReference`) and set its ``settings``; its
    values become plain dicts. A reference made at once is returned as it is."""
    if isinstance(reference.series, PendingValues):
        pending = reference.series.pending
        pending.wait()
        reference.series, reference.charts = dict(reference.series.items()), dict(reference.charts.items())
        reference.settings = pending.settings
    return reference


#: Reference methods a run on a cluster runs in the client, before the viewpoints' tasks: reading
#: tables costs nothing, and the spectral photographs are one cached set with one session file.
CLIENT_REFERENCE_METHODS = ("measurements", "spectral")

#: Reference methods by name (colour-science style: one function per method, one dispatcher,
#: :meth:`ExperimentChain.reference`).
REFERENCE_METHODS: dict[str, Callable[[RunState], Reference]] = {
    "measurements": reference_from_measurements,
    "rgb": reference_from_twin,
    "spectral": reference_from_spectral_photographs,
}


def reference_method(config: ExperimentConfig) -> str | None:
    """The name in :data:`REFERENCE_METHODS` an experiment asks for; None in prediction mode."""
    if config.measurements_lab is not None:
        return "measurements"
    if config.synthetic_reference is not None:
        return getattr(config.synthetic_reference, "kind", "rgb")
    return None



#: What each reference method is, in a line, for the manifest and the report.
REFERENCE_DESCRIPTIONS = {
    "measurements": "measured: the Lab and chart tables of real photographs ([measurements])",
    "rgb": "synthetic, rgb: the twin's own renders with hidden materials, camera gains and noise",
    "spectral": "synthetic, spectral: simulated photographs (spectral transport, LED and chart spectra, a "
                "camera's sensitivities, sensor noise, raw development)",
}


def synthetic_reference_keys(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The keys of ``[synthetic_reference]`` that a synthetic reference of ``kind`` reads, and those
    it ignores: the keys the experiment schema describes as ``"<other kind>: ..."`` belong to the
    other kind (one place: :data:`grasspixel.experiment.config.SCHEMA`).

    Examples
    --------
    >>> used, ignored = synthetic_reference_keys("spectral")
    >>> "spp" in used, "seed" in used, "yellow" in ignored, "exposure" in ignored
    (True, True, True, True)
    >>> "yellow" in synthetic_reference_keys("rgb")[0], "spp" in synthetic_reference_keys("rgb")[1]
    (True, True)
    """
    from grasspixel.experiment.config import REFERENCE_KINDS, SCHEMA

    others = tuple(f"{k}:" for k in REFERENCE_KINDS if k != kind)
    table = SCHEMA["synthetic_reference"]
    used = tuple(key for key, text in table.items() if not text.startswith(others))
    return used, tuple(key for key in table if key not in used)


def reference_record(config: ExperimentConfig, reference: Reference) -> dict[str, Any]:
    """The manifest's ``reference``: the method used (None in prediction mode), what it is, the
    experiment keys it read and ignored, and its settings (the tables read, or the synthetic
    reference's own record)."""
    kind = reference_method(config)
    if kind is None:
        return {"kind": None, "description": "none: prediction mode", "settings": None}
    if kind == "measurements":
        return {"kind": kind, "description": REFERENCE_DESCRIPTIONS[kind],
                "settings": {"lab": str(config.measurements_lab), "chart": str(config.measurements_chart)}}
    used, ignored = synthetic_reference_keys(kind)
    return {"kind": kind, "description": REFERENCE_DESCRIPTIONS.get(kind, kind),
            "keys_used": [f"synthetic_reference.{k}" for k in used],
            "keys_ignored": [f"synthetic_reference.{k}" for k in ignored], "settings": reference.settings}


def prediction_target(view: Viewpoint, lengths: Sequence[float], chart_name: str, reference_chart: Any = None) -> Any:
    """A prediction target: the datasheet chart as the correction target, no measured Lab.

    The evaluator only uses the target's chart in prediction mode; the Lab rows are a neutral
    placeholder never compared with anything. ``reference_chart`` (a
    :class:`grasspixel.tables.ChartMeasurement`) replaces the datasheet chart: a seat of
    ``[display]`` is corrected to the reference chart of its nearest viewpoint.
    """
    from grasspixel.calibrate import CalibrationTarget
    from grasspixel.color import get_chart
    from grasspixel.tables import ChartMeasurement, LabSeries

    series = LabSeries(view.room, view.distance_m, view.angle_deg, np.asarray(lengths, float),
                       np.tile([50.0, 0.0, 0.0], (len(lengths), 1)))
    if reference_chart is None:
        chart = get_chart(chart_name)
        patch_ids, rgb = tuple(chart.patch_ids), np.asarray(chart.reflectance_acescg, float)
    else:
        patch_ids, rgb = tuple(reference_chart.patch_ids), np.asarray(reference_chart.rgb, float)
    measurement = ChartMeasurement(view.room, view.distance_m, view.angle_deg, patch_ids, rgb)
    return CalibrationTarget(series, measurement, (float(lengths[0]),))


def reference_labs_at(series: Any, lengths: Sequence[float]) -> np.ndarray:
    """The reference Lab at each of ``lengths`` (the nearest measured length; the reference step has
    checked that every length of the run is measured).

    Examples
    --------
    >>> from grasspixel.tables import LabSeries
    >>> s = LabSeries("room", 3.0, 0.0, [0.0, 7.5, 15.0], [[60, 0, 45], [52, -8, 40], [40, -20, 30]])
    >>> reference_labs_at(s, [15.0, 0.0])[:, 0].tolist()
    [40.0, 60.0]
    """
    return np.array([series.labs[int(np.argmin(np.abs(series.lengths_mm - length)))] for length in lengths])
