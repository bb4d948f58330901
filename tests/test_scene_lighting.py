"""Lighting: photometry of the ISO 3664 booth, HDRI colour conversion and orientation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasspixel.color import srgb_linear_to_acescg
from grasspixel.errors import DataFileError, InputError
from grasspixel.scene.lighting import (
    LUMINANCE_WEIGHTS,
    classroom,
    daylight_acescg,
    environment_from_name,
    hdri,
    iso3664_booth,
    luminance,
    park,
    polygon_illuminance,
    uniform,
)


def _irradiance_lx(mi, entries: dict, point, normal=(0.0, 0.0, 1.0), spp=4096, max_depth=16, seed=0):
    """Illuminance (lx) at ``point`` measured as E = pi L / rho on a rendered white diffuse patch.

    A 2 cm Lambertian square of reflectance 1 lies at the point facing ``normal``; a narrow camera
    5 cm in front of it sees only the square. Mitsuba's next-event estimation samples the lamps
    and the environment map, so the estimate converges fast (an ``irradiancemeter`` finds small
    lamps only by chance).
    """
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.cross(normal, [0.0, 1.0, 0.0] if abs(normal[1]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    patch = np.eye(4)
    patch[:3, 0], patch[:3, 1], patch[:3, 2], patch[:3, 3] = u * 0.01, v * 0.01, normal, point
    eye = np.asarray(point, float) + 0.05 * normal
    camera = np.eye(4)
    camera[:3, 0], camera[:3, 1], camera[:3, 2], camera[:3, 3] = u, v, -normal, eye
    scene = dict(entries)
    scene.update(
        {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": max_depth, "rr_depth": max_depth},
            "patch": {
                "type": "rectangle",
                "to_world": mi.ScalarTransform4f(patch.tolist()),
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 1.0}},
            },
            "sensor": {
                "type": "perspective",
                "fov": 5.0,
                "to_world": mi.ScalarTransform4f(camera.tolist()),
                "film": {"type": "hdrfilm", "width": 4, "height": 4, "rfilter": {"type": "box"},
                         "pixel_format": "rgb"},
                "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
            },
        }
    )
    image = np.array(mi.render(mi.load_dict(scene)), dtype=np.float64)
    return float(math.pi * luminance(image.reshape(-1, 3).mean(axis=0)))


# --- photometry -------------------------------------------------------------------------------


def test_polygon_illuminance_matches_numerical_quadrature():
    booth = iso3664_booth()
    point = booth.pixel_top_m
    for polygon in booth.lamp_polygons_m():
        center = polygon.mean(axis=0)
        edge_u, edge_v = (polygon[1] - polygon[0]), (polygon[3] - polygon[0])
        normal = np.cross(edge_u, edge_v)
        normal /= np.linalg.norm(normal)
        n = 400
        s = (np.arange(n) + 0.5) / n
        grid = polygon[0] + s[:, None, None] * edge_u + s[None, :, None] * edge_v
        r = point - grid
        dist = np.linalg.norm(r, axis=-1)
        cos_emitter = (r @ normal) / dist
        cos_receiver = -(r @ [0.0, 0.0, 1.0]) / dist
        area = np.linalg.norm(edge_u) * np.linalg.norm(edge_v)
        numeric = float((cos_emitter * cos_receiver / dist**2).sum() * area / n**2)
        assert polygon_illuminance(polygon, point) == pytest.approx(numeric, rel=1e-5)
        assert np.dot(normal, point - center) > 0  # every lamp faces the pixel top


def test_booth_is_set_to_2000_lux_and_reports_its_lamps():
    booth = iso3664_booth()
    assert booth.reference_illuminance_lx == pytest.approx(2000.0, rel=1e-12)
    assert booth.illuminance_lx_at(booth.pixel_top_m) == pytest.approx(2000.0, rel=1e-12)
    # Lamps 0.5 m above the top, symmetric about the pixel axis.
    centers = booth.lamp_centers_m()
    np.testing.assert_allclose(centers[:, 2] - booth.pixel_top_height_m, 0.5)
    np.testing.assert_allclose(centers.sum(axis=0)[:2], 0.0, atol=1e-12)
    # The lamp colour is 5000 K daylight: Y = 1 per unit, warmer (R > B) than the ACES white.
    color = daylight_acescg(5000.0)
    assert luminance(color) == pytest.approx(1.0)
    assert color[0] > color[2]
    assert luminance(booth.lamp_radiance_acescg) == pytest.approx(booth.lamp_luminance_cd_m2)
    # Twice the target, twice the lamp luminance.
    assert iso3664_booth(4000.0).lamp_luminance_cd_m2 == pytest.approx(2 * booth.lamp_luminance_cd_m2)


def test_booth_illuminance_measured_by_mitsuba_within_2_percent(mitsuba):
    mi = mitsuba
    booth = iso3664_booth()
    top = booth.pixel_top_m + [0.0, 0.0, 1e-4]
    direct = _irradiance_lx(mi, booth.to_mitsuba(), top, max_depth=2)
    total = _irradiance_lx(mi, booth.to_mitsuba(), top, max_depth=16, seed=1)
    print(f"booth on the pixel top: direct {direct:.1f} lx, with room interreflections {total:.1f} lx")
    assert direct == pytest.approx(2000.0, rel=0.01)
    assert total == pytest.approx(2000.0, rel=0.02)
    assert total >= direct * 0.995  # the gray room can only add light


def test_uniform_environment_illuminance():
    env = uniform((1.0, 1.0, 1.0))
    assert env.reference_illuminance_lx == pytest.approx(math.pi * LUMINANCE_WEIGHTS.sum())
    with pytest.raises(InputError, match="radiance_rgb"):
        uniform((1.0, -1.0, 1.0))


# --- HDRI -------------------------------------------------------------------------------------


def _write_exr(path, rgb):
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}) as exr:
        exr.write(str(path))


def test_gray_rec709_stays_gray_in_acescg(tmp_path):
    rgb = np.full((64, 128, 3), 0.18, np.float32)
    rgb[50, 5] = (1.0, 0.5, 0.25)  # below the horizon: not in the horizontal illuminance
    path = tmp_path / "gray.exr"
    _write_exr(path, rgb)
    env = hdri(path)
    # Gray to 1e-4 (the CAT02 matrix maps the D65 white to the ACES white to that precision).
    np.testing.assert_allclose(env.radiance_acescg[0, 0], [0.18, 0.18, 0.18], rtol=2e-4)
    np.testing.assert_allclose(env.radiance_acescg[50, 5], srgb_linear_to_acescg([1.0, 0.5, 0.25]), rtol=1e-5)
    # A gray sky of radiance 0.18 gives 0.18 pi lx on a horizontal plane.
    assert env.reference_illuminance_lx == pytest.approx(0.18 * math.pi, rel=2e-3)


def test_radiance_hdr_files_read_like_exr(mitsuba, tmp_path):
    mi = mitsuba
    rgb = np.random.default_rng(1).uniform(0.1, 2.0, (16, 32, 3)).astype(np.float32)
    _write_exr(tmp_path / "map.exr", rgb)
    mi.Bitmap(rgb).write(str(tmp_path / "map.hdr"))  # RGBE: about 8 bits of mantissa
    from_exr, from_hdr = hdri(tmp_path / "map.exr"), hdri(tmp_path / "map.hdr")
    np.testing.assert_allclose(from_hdr.radiance_acescg, from_exr.radiance_acescg, rtol=0.02, atol=0.01)
    assert from_hdr.sha256 != from_exr.sha256


def test_rotation_moves_a_bright_spot_as_documented(mitsuba, tmp_path):
    mi = mitsuba
    height, width = 32, 64
    rgb = np.full((height, width, 3), 1e-3, np.float32)
    rgb[height // 2 - 1 : height // 2 + 1, width // 2 - 1 : width // 2 + 1] = 100.0  # centre, horizon
    rgb[0, :] = 5.0  # top row: the zenith
    path = tmp_path / "spot.exr"
    _write_exr(path, rgb)

    def radiance_toward(env, direction):
        emitter = mi.load_dict(env.to_mitsuba()["environment"])
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*[-float(c) for c in direction])
        return float(np.array(emitter.eval(si)).reshape(-1)[1])

    east, north, west, up = (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)
    env0 = hdri(path, rotation_deg=0.0)
    assert radiance_toward(env0, east) > 50.0
    assert radiance_toward(env0, north) < 0.01
    assert radiance_toward(env0, up) == pytest.approx(5.0, rel=0.05)
    env90 = hdri(path, rotation_deg=90.0)
    assert radiance_toward(env90, north) > 50.0
    assert radiance_toward(env90, east) < 0.01
    # u = 0.75 faces -y at rotation 0 (not mirrored): put the spot there.
    rgb2 = np.full((height, width, 3), 1e-3, np.float32)
    rgb2[height // 2 - 1 : height // 2 + 1, 3 * width // 4 - 1 : 3 * width // 4 + 1] = 100.0
    path2 = tmp_path / "spot2.exr"
    _write_exr(path2, rgb2)
    assert radiance_toward(hdri(path2), west) > 50.0


def test_packaged_hdris_are_scaled_to_their_documented_illuminance_and_agree_with_mitsuba(mitsuba):
    mi = mitsuba
    room, garden = classroom(), park()
    assert room.reference_illuminance_lx == pytest.approx(500.0, rel=1e-9)
    assert garden.reference_illuminance_lx == pytest.approx(10000.0, rel=1e-9)
    # The upward irradiance Mitsuba measures equals the map integral: the up axis is right
    # (the downward hemisphere of the classroom is 7 times darker).
    measured = _irradiance_lx(mi, room.to_mitsuba(), (0.0, 0.0, 0.3), spp=4096, max_depth=2)
    print(f"classroom horizontal illuminance: map integral 500.0 lx, Mitsuba {measured:.1f} lx")
    assert measured == pytest.approx(500.0, rel=0.02)
    down = room.illuminance_lx_at((0, 0, 0), (0, 0, -1))
    assert down < 0.5 * 500.0


def test_environment_from_name_and_errors(tmp_path):
    assert environment_from_name("iso3664").name == "iso3664"
    assert environment_from_name("classroom").name == "classroom"
    with pytest.raises(InputError, match="moon"):
        environment_from_name("moon")
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    with pytest.raises(DataFileError, match="bad.exr"):
        hdri(bad)
    with pytest.raises(InputError, match="scale"):
        hdri(bad, scale=-1.0)


def test_describe_changes_with_inputs():
    assert iso3664_booth().describe() != iso3664_booth(1800.0).describe()
    assert classroom().describe() != classroom(rotation_deg=10.0).describe()
    assert classroom().describe() != park().describe()


def test_rooms_are_records_in_one_registry():
    """Rooms as records (issue 23): the scene, the experiment files and the spectral reference read
    one registry; a user's HDRI is a record too, lit by daylight and developed as the booth's photos."""
    from grasspixel.experiment.config import ENVIRONMENT_PRESETS
    from grasspixel.reference.camera import BOOTH_DEVELOPMENT, CLASSROOM_DEVELOPMENT, development_for
    from grasspixel.reference.spectra import classroom_lamp_spd, hdri_light_spd
    from grasspixel.scene.lighting import ENVIRONMENT_NAMES, ROOMS, room_for

    assert ENVIRONMENT_NAMES == tuple(ROOMS) and set(ENVIRONMENT_PRESETS) == {"iso3664", "classroom", "park"}
    assert development_for("classroom") == CLASSROOM_DEVELOPMENT and development_for("iso3664") == BOOTH_DEVELOPMENT
    assert np.array_equal(hdri_light_spd("classroom"), classroom_lamp_spd()) and hdri_light_spd("park") is None
    hall = room_for("/data/maps/old_classroom_hall.exr")
    assert (hall.name, hall.lamp, hall.development, hall.preset) == ("old_classroom_hall", None, "booth", False)
    assert development_for("old_classroom_hall") == BOOTH_DEVELOPMENT  # a record, not a word in the name
    for name, room in ROOMS.items():
        if room.illuminance_lx is not None:
            assert environment_from_name(name).reference_illuminance_lx == pytest.approx(room.illuminance_lx, rel=1e-6)
