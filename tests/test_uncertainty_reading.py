"""The Cycles sub-surface reading as a study parameter (issue 24): it applies only where it means
something (Cycles and the sub-surface model), and the render simulator renders it with a Cycles
engine of that reading (the reading is in the engine's cache tag)."""

from __future__ import annotations

import pytest

from grasspixel.errors import InputError
from grasspixel.measure.measurement import MeasurementSettings
from grasspixel.render.cycles import DEFAULT_SUBSURFACE_READING, SUBSURFACE_READINGS, CyclesRenderer
from grasspixel.scene import GrassMaterials
from grasspixel.uncertainty.parameters import Configuration, apply_values, get_parameter, parameter_range
from grasspixel.uncertainty.simulators import SweepSimulator

NAME = "cycles_subsurface_reading"


def _configuration(engine: str, model: str) -> Configuration:
    return Configuration.nominal("iso3664", materials=GrassMaterials(model=model),
                                 settings=MeasurementSettings(engine=engine))


def test_the_reading_is_a_discrete_parameter_of_the_registry_s_readings_applying_to_cycles_subsurface_only():
    parameter = get_parameter(NAME)
    assert parameter.discrete and set(parameter.levels) == set(SUBSURFACE_READINGS)
    assert parameter.nominal == DEFAULT_SUBSURFACE_READING == "both"  # read from CyclesRenderer's default
    assert parameter.applies(_configuration("cycles", "subsurface"))
    assert not parameter.applies(_configuration("cycles", "thin"))
    assert not parameter.applies(_configuration("mitsuba", "subsurface"))
    assert apply_values(_configuration("cycles", "subsurface"), {NAME: "radius_color"}).cycles_reading == "radius_color"
    with pytest.raises(InputError, match=NAME):
        parameter_range(NAME, levels=["subsurface_color", "a third reading"])


def test_the_simulator_renders_a_reading_with_a_cycles_engine_of_that_reading():
    base = CyclesRenderer(device="CPU", threads=1)  # no Blender until it renders
    simulator = SweepSimulator({}, [0.0, 15.0], renderer=base)
    nominal = _configuration("cycles", "subsurface")
    assert simulator.engine_for(nominal) is base
    assert simulator.engine_for(apply_values(nominal, {NAME: DEFAULT_SUBSURFACE_READING})) is base
    other = simulator.engine_for(apply_values(nominal, {NAME: "radius_color"}))
    assert (other.reading, other.threads, other.device) == ("radius_color", 1, "CPU") and other is not base
    assert simulator.engine_for(apply_values(nominal, {NAME: "radius_color"})) is other  # one per reading

    class Mitsuba:
        name = "mitsuba"

    simulator = SweepSimulator({}, [0.0, 15.0], renderer=Mitsuba())
    with pytest.raises(InputError, match="needs the cycles engine"):
        simulator.engine_for(apply_values(nominal, {NAME: "radius_color"}))
