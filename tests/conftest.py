"""Shared fixtures: the Mitsuba variant (set once per session) and small scenes of our own.

:class:`FurnaceScene` is a real Mitsuba scene (a diffuse sphere of per-channel albedo ``rho``
under a uniform white environment, seen by a camera with the project's 2470 x 1636 px frame); it
satisfies the render engine's ``to_mitsuba`` / ``describe`` contract, so render tests need
nothing from the scene stage.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import os

import numpy as np
import pytest

# The suite's runs calibrate and sweep their viewpoints one after the other in the test's process:
# a run's default on a 2-core machine is two viewpoints at once, each in a fresh process
# (grasspixel.experiment.distributed.viewpoint_processes), whose start-up (Python, Mitsuba, the
# scene) is most of a tiny test run's time. The tests of that path set the variable themselves
# (tests/test_experiment_processes.py compares 1 and 2 processes; tests/test_demo_smoke.py runs
# the quick demo as a user gets it).
os.environ.setdefault("GRASSPIXEL_VIEWPOINT_PROCESSES", "1")


def assert_same_as_a_fresh_load(image, fresh_render: Callable[[], "np.ndarray"], loads: int = 2) -> None:
    """``image`` is bit for bit the render of every one of ``loads`` fresh loads of the same scene.

    Two fresh loads of the same scene dictionary with the same seed give the same image since the
    render stage loads scenes without Mitsuba's mesh merging, whose shape and emitter order
    changed from load to load (:func:`grasspixel.render.backend.load_scene_dict`). Before, 2 of 8
    processes rendered another image (the booth's two lamps swapped), and this helper had to accept
    any one of four loads.
    """
    for number in range(loads):
        fresh = fresh_render()
        assert np.array_equal(image, fresh), (
            f"fresh load {number + 1} of {loads} differs from the image in "
            f"{int(np.sum(np.any(image != fresh, axis=-1)))} pixels"
        )


@pytest.fixture(scope="session")
def mitsuba():
    """The mitsuba module with the variant grasspixel selects (once per session)."""
    from grasspixel.render.backend import ensure_mitsuba

    return ensure_mitsuba()


@dataclass(frozen=True)
class FurnaceScene:
    """A diffuse sphere (radius 0.5 m, 3 m from the camera) under uniform radiance ``radiance``.

    A convex object sees only the environment (no interreflection), so every point of it
    receives irradiance ``pi * radiance`` and a Lambertian surface of albedo rho leaves radiance
    ``rho * radiance`` exactly, in each RGB channel independently.
    """

    rho: tuple[float, float, float] = (0.2, 0.5, 0.8)
    radiance: float = 1.0
    fov_deg: float = 15.0

    def describe(self) -> dict:
        return {"kind": "furnace", "fov_deg": self.fov_deg, "radiance": self.radiance,
                "materials": {"rho": list(self.rho)}}

    def to_mitsuba(self, window_px=None, spp=16, seed=0, max_depth=8) -> dict:
        import mitsuba as mi

        film = {"type": "hdrfilm", "width": 2470, "height": 1636, "rfilter": {"type": "box"},
                "pixel_format": "rgb"}
        if window_px is not None:
            x0, y0, x1, y1 = (int(v) for v in window_px)
            film.update(crop_offset_x=x0, crop_offset_y=y0, crop_width=x1 - x0, crop_height=y1 - y0)
        return {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": int(max_depth)},
            "sensor": {
                "type": "perspective",
                "fov": self.fov_deg,
                "fov_axis": "x",
                "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 3], target=[0, 0, 0], up=[0, 1, 0]),
                "film": film,
                "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
            },
            "environment": {"type": "constant", "radiance": {"type": "rgb", "value": self.radiance}},
            "ball": {"type": "sphere", "radius": 0.5,
                     "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(self.rho)}}},
        }


@pytest.fixture
def furnace_scene():
    """Factory of :class:`FurnaceScene`."""
    return FurnaceScene
