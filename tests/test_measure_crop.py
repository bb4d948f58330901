"""The paper's crop (Sections 3.3, 4.2): a centred square wholly inside the pixel as it is seen."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasspixel.errors import InputError
from grasspixel.measure.crop import centred_square, foundation_top_quad_px, pixel_crop, points_in_polygon, trace_window


def _inside_fraction(window, quad, samples: int = 4) -> float:
    """Fraction of the window's pixels whose whole footprint (a grid of points over each pixel,
    edges and corners included) lies inside the quad, tested point by point with matplotlib's
    polygon test (not the crop's own)."""
    from matplotlib.path import Path

    x0, y0, x1, y1 = window
    offsets = np.linspace(0.0, 1.0, samples)
    ox, oy = np.meshgrid(offsets, offsets)
    path = Path(np.asarray(quad, float))
    inside = []
    for j in range(y0, y1):
        for i in range(x0, x1):
            points = np.stack([i + ox.ravel(), j + oy.ravel()], axis=1)
            inside.append(bool(np.all(path.contains_points(points, radius=1e-6)
                                      | path.contains_points(points, radius=-1e-6))))
    return float(np.mean(inside))


def test_every_measured_pixel_looks_at_the_pixel_at_all_12_viewpoints(mitsuba):
    """The default crop (the paper's square about the pixel's centre) lies inside the pixel as it is
    seen; its rays hit the pixel's grass or top (or look down a slit) or, over the far yellow tips,
    the frame's top plate behind it, never anything beside or before it, at the shortest and the
    longest green."""
    from grasspixel.measure.crop import pixel_outline_px
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import PAPER_VIEWPOINTS, build_scene, environment_from_name

    design, room = GrassPixelDesign(), environment_from_name("iso3664")
    for viewpoint in PAPER_VIEWPOINTS:
        for length_mm in (0.0, design.max_green_length_mm):
            scene = build_scene(design, length_mm, viewpoint, room)
            outline = pixel_outline_px(scene)
            window = pixel_crop(scene)
            x0, y0, x1, y1 = window
            assert x1 - x0 == y1 - y0 >= 8, (viewpoint, window)  # a square of a useful size
            assert _inside_fraction(window, outline) == 1.0, (viewpoint, window)
            # the largest: one pixel more on each side leaves the outline
            assert _inside_fraction((x0 - 1, y0 - 1, x1 + 1, y1 + 1), outline) < 1.0
            into, behind = trace_window(scene, window)
            assert into + behind == 1.0, (viewpoint, length_mm, into, behind)
            # measured: 0.74 (3 m, 90 deg, 0 mm, where the view runs along the slits) to 0.99 (bench/crop.py)
            assert into >= 0.7, (viewpoint, length_mm, into)
    # the test can fail: the same square moved just beside the pixel's outline sees the plate there
    side, right = x1 - x0, int(np.ceil(outline[:, 0].max()))
    into, behind = trace_window(scene, (right + 2, y0, right + 2 + side, y1))
    assert into < 0.5 and into + behind < 1.0


def test_the_top_crop_lies_inside_the_projected_foundation_top_at_all_12_viewpoints(mitsuba):
    from grasspixel.pixel import GrassPixelDesign
    from grasspixel.scene import PAPER_VIEWPOINTS, build_scene, environment_from_name

    design, room = GrassPixelDesign(), environment_from_name("iso3664")
    bbox_fractions = []
    for viewpoint in PAPER_VIEWPOINTS:
        scene = build_scene(design, 0.0, viewpoint, room)
        quad = foundation_top_quad_px(scene)
        window = pixel_crop(scene, "top")
        assert trace_window(scene, window, 1)[0] == 1.0, viewpoint  # every ray hits the pixel
        x0, y0, x1, y1 = window
        assert x1 - x0 == y1 - y0 >= 8, (viewpoint, window)
        assert _inside_fraction(window, quad) == 1.0, (viewpoint, window)
        # centred on the projected centre of the top, to within a pixel
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        assert np.all(np.abs(centre - quad.mean(axis=0)) <= 1.5)
        assert _inside_fraction((x0 - 1, y0 - 1, x1 + 1, y1 + 1), quad) < 1.0
        bbox_fractions.append(_inside_fraction(tuple(scene.pixel_window_px), quad))
    # the test can fail: the bounding box of the projected top is partly plate at oblique views
    assert min(bbox_fractions) < 0.7


def test_crop_size_shrinks_the_square_about_the_same_centre():
    quad = [[100.0, 50.0], [180.0, 60.0], [170.0, 120.0], [95.0, 110.0]]
    full = centred_square(quad)
    half = centred_square(quad, 0.5)
    assert half[2] - half[0] == (full[2] - full[0]) // 2
    assert abs((half[0] + half[2]) - (full[0] + full[2])) <= 1
    with pytest.raises(InputError, match="crop_size"):
        centred_square(quad, 1.5)
    with pytest.raises(InputError, match="convex"):
        centred_square([[0, 0], [10, 10], [10, 0], [0, 10]])


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 6.28), st.floats(8.0, 60.0), st.floats(0.3, 1.0), st.floats(-0.4, 0.4),
       st.floats(0.0, 0.99), st.floats(0.0, 0.99))
def test_the_square_lies_inside_any_convex_quad(angle, radius, aspect, shear, dx, dy):
    # a parallelogram-like convex quad, turned, sheared and placed at a sub-pixel offset
    base = np.array([[-1, -aspect], [1, -aspect], [1, aspect], [-1, aspect]], float)
    base[:, 0] += shear * base[:, 1]
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    quad = base @ rotation.T * radius + np.array([200.0 + dx, 150.0 + dy])
    try:
        window = centred_square(quad)
    except InputError:
        return  # too thin to hold a pixel at its centre
    x0, y0, x1, y1 = window
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    assert np.all(points_in_polygon(corners, quad))
    assert x1 - x0 == y1 - y0 >= 1
