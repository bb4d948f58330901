"""The audience of ``[display]``: one sweep per seat, every seat's own control table, one shared table.

Each seat of the seating area is a viewpoint whose camera stands at the seat's eye height (a
:class:`~grasspixel.scene.camera.Viewpoint` whose ``height_m`` is the eye height).
:func:`seat_plan` says, per environment and seat, what its sweep is:

- a seat that *is* a viewpoint of the experiment (same environment, distance and angle, and the
  eye height is ``[viewpoints] camera_height_m``) reuses that viewpoint's sweep: no render;
- any other seat is swept by the runner's sweep step
  (:meth:`~grasspixel.experiment.runner.ExperimentChain.sweep`), once, through the render cache,
  with the materials calibrated at its *nearest* viewpoint of the same environment (the default
  materials in prediction mode) and corrected to that viewpoint's reference chart (the datasheet
  chart in prediction mode). Nearest: the smallest distance between the seat's eyes and the
  viewpoint's camera (``camera_height_m``); ties go to the viewpoint listed first.

:func:`audience_result` then gives each environment's tables
(:func:`grasspixel.mapping.audience_lut`): every seat's own table and the one shared table that
minimizes the worst seat per level.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from grasspixel.errors import InputError
from grasspixel.experiment.config import AudienceSpec, ExperimentConfig
from grasspixel.experiment.records import Key
from grasspixel.scene.camera import Viewpoint

__all__ = ["PlannedSeat", "SeatSweep", "AudienceTables", "Audience", "seat_plan", "new_seats", "audience_result"]


@dataclass(frozen=True)
class PlannedSeat:
    """One seat of one environment: its view (the seat's eyes, in that room), the viewpoint whose
    sweep it is (None: swept anew) and the viewpoint whose calibration and chart it uses."""

    view: Viewpoint
    same_as: Key | None
    nearest: Key


@dataclass(frozen=True)
class SeatSweep:
    """A planned seat and its Lab series (a :class:`grasspixel.tables.LabSeries`)."""

    planned: PlannedSeat
    series: Any


@dataclass
class AudienceTables:
    """One environment's audience: its seats in order, their tables (a
    :class:`grasspixel.mapping.AudienceLut`), or the problem that left it without tables."""

    environment: str
    seats: list[SeatSweep]
    tables: Any = None
    problem: str | None = None


@dataclass
class Audience:
    """What ``[display]`` gave: the settings and one :class:`AudienceTables` per environment."""

    spec: AudienceSpec
    environments: list[AudienceTables] = field(default_factory=list)

    def rows(self) -> list[Any]:
        """``audience.csv``'s rows (:class:`grasspixel.tables.AudienceRow`), environments with tables."""
        from grasspixel.tables import AudienceRow

        return [AudienceRow(env.environment, s.planned.view.distance_m, s.planned.view.angle_deg,
                            s.planned.view.height_m, fit.own.r_squared, fit.own.max_delta_e,
                            fit.shared_r_squared, fit.shared_max_delta_e)
                for env in self.environments if env.tables is not None
                for s, fit in zip(env.seats, env.tables.seats)]

    def shared_tables(self) -> list[Any]:
        """``shared_lut.csv``'s tables (:class:`grasspixel.tables.LutTable`, ``shared``): per level
        the shared length, and the Lab columns of the seat that is worst served at that level."""
        from grasspixel.tables import LutTable

        tables = []
        for env in self.environments:
            if env.tables is None:
                continue
            result, fits = env.tables, env.tables.seats
            worst = [fits[int(s)] for s in result.worst_seat]
            level = range(result.levels)
            tables.append(LutTable(
                env.environment, math.nan, math.nan, result.lengths_mm,
                [worst[g].own.target_labs[g] for g in level], [worst[g].shared_predicted_labs[g] for g in level],
                result.worst_delta_e, [worst[g].shared_delta_e_from_g0[g] for g in level]))
        return tables

    def document(self, version: str) -> dict[str, Any]:
        """``audience.json`` (keys in ``docs/display.md``)."""
        spec = self.spec
        entries = []
        for env in self.environments:
            seats = [{"distance_m": s.planned.view.distance_m, "angle_deg": s.planned.view.angle_deg,
                      "eye_height_m": s.planned.view.height_m,
                      "sweep_of": None if s.planned.same_as is None else _viewpoint_dict(s.planned.same_as),
                      "materials_of": _viewpoint_dict(s.planned.nearest)} for s in env.seats]
            if env.tables is not None:
                for seat, fit in zip(seats, env.tables.seats):
                    seat.update(fit.to_dict())
            shared = None if env.tables is None else env.tables.to_dict()
            entries.append({"environment": env.environment, "problem": env.problem, "shared": shared,
                            "seats": seats})
        return {"grasspixel_version": version, "bits": spec.bits, "levels": 2 ** spec.bits,
                "tolerance": spec.tolerance, "step_mm": spec.step_mm, "environments": entries}


def _viewpoint_dict(key: Key) -> dict[str, Any]:
    return {"environment": key[0], "distance_m": key[1], "angle_deg": key[2]}


def _nearest(config: ExperimentConfig, environment: str, seat: Viewpoint) -> Key:
    """The viewpoint of ``environment`` whose camera is nearest the seat's eyes (first on ties)."""
    def position(distance_m: float, angle_deg: float, height_m: float) -> np.ndarray:
        theta = math.radians(angle_deg)
        return np.array([distance_m * math.cos(theta), distance_m * math.sin(theta), height_m])

    eyes = position(seat.distance_m, seat.angle_deg, seat.height_m)
    gaps = [float(np.linalg.norm(position(d, a, config.camera_height_m) - eyes)) for d, a in config.viewpoints]
    d, a = config.viewpoints[int(np.argmin(gaps))]
    return (environment, d, a)


def seat_plan(config: ExperimentConfig) -> list[PlannedSeat]:
    """Every seat of ``[display]`` in every environment of it, in order (environments, then seats),
    with the sweep it reuses or the viewpoint whose materials it is swept with (module docstring)."""
    spec = config.display
    if spec is None:
        return []
    planned = []
    for environment in spec.environments:
        for seat in spec.seats:
            key = (environment, seat.distance_m, seat.angle_deg)
            same = (seat.distance_m, seat.angle_deg) in config.viewpoints and seat.height_m == config.camera_height_m
            planned.append(PlannedSeat(dataclasses.replace(seat, room=environment), key if same else None,
                                       key if same else _nearest(config, environment, seat)))
    return planned


def new_seats(config: ExperimentConfig) -> list[PlannedSeat]:
    """The seats that need a sweep of their own (no viewpoint of the run is that seat)."""
    return [p for p in seat_plan(config) if p.same_as is None]


def audience_result(spec: AudienceSpec, sweeps: Sequence[SeatSweep]) -> Audience:
    """Each environment's tables from its seats' series (:func:`grasspixel.mapping.audience_lut`).

    A seat whose series cannot make a control table (not monotone enough, ends of one colour)
    leaves its environment without tables: the problem is recorded (``audience.json``, the report)
    instead of failing a finished run.
    """
    from grasspixel.mapping import audience_lut

    audience = Audience(spec)
    for environment in spec.environments:
        seats = [s for s in sweeps if s.planned.view.room == environment]
        entry = AudienceTables(environment, seats)
        try:
            entry.tables = audience_lut(seats[0].series.lengths_mm, [s.series.labs for s in seats], spec.bits,
                                        spec.step_mm, spec.tolerance)
        except InputError as error:  # "seat 3: labs: ..." names the seat by its place
            match = re.match(r"seat (\d+): (.*)", str(error), re.S)
            seat = seats[int(match.group(1))].planned.view if match else None
            entry.problem = str(error) if seat is None else (
                f"seat d={seat.distance_m:g} m, theta={seat.angle_deg:g} deg, eyes at {seat.height_m:g} m: "
                f"{match.group(2)}")
        audience.environments.append(entry)
    return audience
