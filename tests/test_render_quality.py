"""Quality presets: spp from a noise target, and the noise model they rest on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasspixel.errors import InputError
from grasspixel.render.service import RenderService
from grasspixel.measure.sweep import measure_noise_de00
from grasspixel.render.quality import (
    NOISE_CONSTANT_DE00,
    QUALITY_PRESETS,
    Quality,
    chart_spp,
    get_quality,
    noise_constant,
)


def test_presets_are_ordered_by_noise():
    window = (0, 0, 70, 70)
    spp = [QUALITY_PRESETS[name].spp_for(window) for name in ("draft", "default", "final")]
    assert spp[0] < spp[1] < spp[2]
    assert QUALITY_PRESETS["default"].noise_target_de00 <= 0.1
    # the model meets its own target at the chosen spp and not at a quarter of it
    q = QUALITY_PRESETS["default"]
    assert q.expected_noise_de00(window, spp[1]) <= q.noise_target_de00
    assert q.expected_noise_de00(window, max(spp[1] // 4, 1)) > q.noise_target_de00
    assert NOISE_CONSTANT_DE00 > 0


def test_unknown_preset_and_bad_targets():
    with pytest.raises(InputError, match="draft, default, final"):
        get_quality("best")
    with pytest.raises(InputError):
        Quality("x", 0.0)
    with pytest.raises(InputError):
        Quality("x", 0.1, min_spp=8, max_spp=4)


def test_chart_spp_matches_patch_noise_to_window_noise():
    boxes = np.array([[0, 0, 20, 20], [30, 0, 70, 40]])
    # smallest patch: 20 x 20 -> 10 x 10 sampled after a 0.25 inset; window 50 x 40 = 2000 px
    assert chart_spp(8, (0, 0, 50, 40), boxes) == 8 * 2000 // 100


def test_noise_falls_as_one_over_root_samples(mitsuba, furnace_scene):
    """The model noise ~ K / sqrt(spp * pixels) that the presets rest on, measured on a furnace."""
    scene = furnace_scene(rho=(0.6, 0.4, 0.2))
    service = RenderService()
    window = (1219, 810, 1251, 826)  # 32 x 16 px
    constants = {}
    for spp in (4, 64):
        # dE00 of one seed pair is one draw of a |normal|-like variable: average several pairs
        noise = np.mean([measure_noise_de00(scene, window, spp, seeds=(2 * k + 1, 2 * k + 2), max_depth=8,
                                            service=service) for k in range(8)])
        constants[spp] = noise_constant(noise, spp, window)
    # K is the same at 16x the samples within the spread of an 8-pair average (~ 1 / sqrt(8) each)
    ratio = constants[64] / constants[4]
    assert abs(math.log(ratio)) <= 3 * math.sqrt(2 / 8), constants
