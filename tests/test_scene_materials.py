"""Grass materials: the scattering-colour mapping, validation, and energy in a rendered slab.

The slab is a 100 x 100 x 1 mm box of the grass material (about a yellow blade's thickness, 10
mean free paths) seen from above under a uniform white sky of radiance 1, so its radiance is its
reflectance plus its transmittance (it is lit from both sides); with a black card below it, its
reflectance alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from grasspixel.color import acescg_to_lab, delta_e00
from grasspixel.errors import InputError
from grasspixel.scene.materials import (
    MEDIA_MODELS,
    MIN_ALPHA,
    GrassMaterials,
    coat_ior,
    scattering_color_to_albedo,
    single_scattering_albedo,
)


def _slab(mi, materials, part="yellow", thickness_mm=1.0, max_depth=1024, rr_depth=None,
          spp=64, seed=0, backing=False):
    """Mean radiance of the slab (per channel) and its standard error over the pixels.

    In millimetres around the origin, like build_scene's Mitsuba frame (SceneFrame).
    """
    slab = {
        "type": "cube",
        "to_world": mi.ScalarTransform4f().translate([0, 0, -thickness_mm / 2]).scale([50.0, 50.0, thickness_mm / 2]),
    }
    slab.update(materials.part_to_mitsuba(part, scene_unit_m=1e-3))
    scene = {
        "type": "scene",
        "integrator": {"type": materials.integrator, "max_depth": max_depth, "rr_depth": rr_depth or max_depth},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
        "slab": slab,
        "sensor": {
            "type": "perspective",
            "fov": 5.0,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 300, 1000], target=[0, 0, 0], up=[0, 0, 1]),
            "film": {"type": "hdrfilm", "width": 16, "height": 16, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        },
    }
    if backing:
        scene["card"] = {
            "type": "rectangle",
            "to_world": mi.ScalarTransform4f().translate([0, 0, -thickness_mm - 0.1]).scale(200.0),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
        }
    image = np.array(mi.render(mi.load_dict(scene)), dtype=np.float64).reshape(-1, 3)
    return image.mean(axis=0), image.std(axis=0) / np.sqrt(len(image))


# --- mapping and validation -------------------------------------------------------------------


def test_mapping_is_monotone_dark_at_0_bright_at_1_brighter_at_2():
    colors = np.linspace(0.0, 2.0, 201)
    albedo = scattering_color_to_albedo(colors)
    single = single_scattering_albedo(albedo)
    assert albedo[0] == 0.0 and single[0] == 0.0
    assert np.all(np.diff(albedo) > 0) and np.all(np.diff(single) > 0)
    assert np.all(single < 1.0)
    assert albedo[100] == pytest.approx(0.8) and albedo[-1] == pytest.approx(0.96)


def test_table_2_parameters_reach_mitsuba():
    refractive = GrassMaterials(model="refractive")
    green = refractive.part_to_mitsuba("green")
    yellow = refractive.part_to_mitsuba("yellow")
    assert green["bsdf"]["type"] == "roughdielectric"
    assert green["bsdf"]["alpha"] == pytest.approx(0.0429) and green["bsdf"]["int_ior"] == pytest.approx(1.518)
    assert yellow["bsdf"]["alpha"] == MIN_ALPHA and yellow["bsdf"]["int_ior"] == pytest.approx(1.49)
    assert yellow["interior"]["sigma_t"] == pytest.approx(1.0 / 1e-4)  # 0.1 mm mean free path, in 1/m
    materials = GrassMaterials()  # the default: the same medium under a thin-dielectric coat
    assert materials.model == "subsurface"
    coated = materials.part_to_mitsuba("green")
    assert coated["bsdf"] == {"type": "thindielectric", "int_ior": coat_ior(1.518), "ext_ior": 1.0}
    assert coated["interior"] == green["interior"]
    assert materials.integrator == "volpath" and refractive.integrator == "volpath"
    assert GrassMaterials(model="thin").integrator == "path"
    assert materials.part_to_mitsuba("frame")["bsdf"]["material"] == "Al"


@pytest.mark.parametrize("ior", [1.2, 1.49, 1.518, 2.4])
def test_coat_reflects_like_one_interface_at_normal_incidence(ior):
    # thindielectric's sheet reflectance 2R/(1+R) at the coat index equals R of one interface
    single = ((ior - 1) / (ior + 1)) ** 2
    n = coat_ior(ior)
    r = ((n - 1) / (n + 1)) ** 2
    assert 2 * r / (1 + r) == pytest.approx(single, rel=1e-12)
    assert 1.0 < n < ior


@pytest.mark.parametrize("bad", [(-0.1, 1, 0), (1, 2.01, 0), (1, 1), (1, 1, float("nan"))])
def test_scattering_colors_outside_0_2_are_rejected_with_the_value(bad):
    with pytest.raises(InputError, match="yellow_scattering_color") as info:
        GrassMaterials(yellow_scattering_color=bad)
    assert "[0.0, 2.0]" in str(info.value) or "three finite" in str(info.value)


def test_whole_search_range_is_accepted_and_other_inputs_validated():
    for corner in [(0, 0, 0), (2, 2, 2), (0.5, 1.5, 2.0)]:
        GrassMaterials(yellow_scattering_color=corner, green_scattering_color=corner)
    with pytest.raises(InputError, match="model"):
        GrassMaterials(model="wax")
    with pytest.raises(InputError, match="scattering_radius_mm"):
        GrassMaterials(scattering_radius_mm=0.0)


def test_describe_changes_with_every_input():
    base = GrassMaterials()
    variants = [
        replace(base, yellow_scattering_color=(1, 1, 0.1)),
        replace(base, green_scattering_color=(0.5, 1.1, 0.5)),
        replace(base, model="thin"),
        replace(base, scattering_radius_mm=0.2),
        replace(base, green_roughness=0.05),
        replace(base, yellow_ior=1.5),
    ]
    descriptions = [repr(sorted(v.describe().items())) for v in [base, *variants]]
    assert len(set(descriptions)) == len(descriptions)


# --- energy in a rendered slab ----------------------------------------------------------------


@pytest.mark.parametrize("model", MEDIA_MODELS)
def test_slab_with_color_1_is_bright_and_converges_with_path_depth(mitsuba, model):
    """A too-shallow path loses energy (a dark grass); the default depth has converged."""
    mi = mitsuba
    white = GrassMaterials(yellow_scattering_color=(1.0, 1.0, 1.0), model=model)
    results = {}
    for depth in (16, 64, 256, 1024, 4096):
        mean, error = _slab(mi, white, max_depth=depth, spp=64, seed=1)
        results[depth] = (float(mean[1]), float(error[1]))
    print(f"{model} slab (R + T) by max_depth:", {d: round(v[0], 4) for d, v in results.items()})
    shallow, default, deepest = results[16][0], results[white.default_max_depth][0], results[4096][0]
    noise = np.hypot(results[1024][1], results[4096][1])
    assert shallow < 0.75 * default  # a shallow path really loses energy (refractive 0.48, coated 0.70)
    assert abs(default - deepest) < 4 * noise + 1e-3  # converged at the default depth
    assert default > 0.55  # bright: reflectance + transmittance of a 1 mm slab of colour 1
    reflectance, _ = _slab(mi, white, backing=True, spp=64, seed=2)
    print(f"{model} slab reflectance over black: {reflectance.round(4).tolist()}")
    assert reflectance[1] > 0.4
    # The colour raises brightness monotonically: 0 dark, 1 bright, 2 brighter.
    levels = [
        _slab(mi, GrassMaterials(yellow_scattering_color=(c, c, c), model=model), spp=32, seed=3)[0][1]
        for c in (0.0, 0.5, 1.0, 2.0)
    ]
    print(f"{model} slab (R + T) at colour 0, 0.5, 1, 2:", np.round(levels, 4).tolist())
    assert levels[0] < 0.1 and np.all(np.diff(levels) > 0.05)


def test_rgb_channels_are_independent_and_follow_their_own_colour(mitsuba):
    mi = mitsuba
    mixed, _ = _slab(mi, GrassMaterials(yellow_scattering_color=(1.0, 0.5, 0.0)), spp=64, seed=4)
    for channel, c in enumerate((1.0, 0.5, 0.0)):
        alone, error = _slab(mi, GrassMaterials(yellow_scattering_color=(c, c, c)), spp=64, seed=4)
        assert mixed[channel] == pytest.approx(alone[channel], abs=6 * error[channel] + 2e-3)


def test_refractive_and_thin_models_agree_roughly_for_a_1mm_slab(mitsuba):
    """The thin model reflects what the refractive model reflects from a 1 mm slab over black, within dE00 5."""
    mi = mitsuba
    worst = 0.0
    for color in [(1.0, 1.0, 0.0), (1.0, 1.0, 1.0)]:
        full = GrassMaterials(yellow_scattering_color=color, model="refractive")
        thin = replace(full, model="thin")
        lab_full = acescg_to_lab(_slab(mi, full, spp=64, seed=5, backing=True)[0])
        lab_thin = acescg_to_lab(_slab(mi, thin, max_depth=32, spp=64, seed=5, backing=True)[0])
        difference = float(delta_e00(lab_full, lab_thin))
        print(f"slab colour {color}: dE00 refractive vs thin = {difference:.2f}")
        worst = max(worst, difference)
    assert worst < 5.0


def test_coated_slab_matches_the_thick_slab_albedo_of_its_colour(mitsuba):
    """The default model's medium is index-matched, the case CKB16's albedo inversion was fitted for:
    a thick slab (10 mm, 100 mean free paths) over black reflects about A = 1 - 0.2**c plus the
    coat's own reflection, less what the coat reflects back in (1 - R at each crossing)."""
    mi = mitsuba
    for c in (0.5, 1.0):
        materials = GrassMaterials(yellow_scattering_color=(c, c, c))
        mean, error = _slab(mi, materials, thickness_mm=10.0, spp=64, seed=6, backing=True)
        albedo = float(scattering_color_to_albedo(c))
        print(f"coated thick slab, colour {c}: reflectance {mean[1]:.4f} +- {error[1]:.4f}, A = {albedo:.4f}")
        assert mean[1] == pytest.approx(albedo, abs=0.08)
