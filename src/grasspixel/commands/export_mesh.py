"""``grasspixel export-mesh``: write the grass pixel's meshes for a mesh viewer (PLY or OBJ).

Example::

    grasspixel export-mesh --length-mm 7.5 --out pixel.ply

The format follows the extension: ``.ply`` (binary, one mesh with a per-vertex display colour for
each part; ``--ascii`` for text) or ``.obj`` (one ``o``/``g`` group per part). Units are mm in the
pixel frame (origin at the centre of the foundation top, z up, slits along y).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from grasspixel.errors import InputError

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export-mesh`` sub-command."""
    parser = subparsers.add_parser(
        "export-mesh",
        help="write the grass pixel's meshes (PLY or OBJ) at a green-grass length",
        description="Write the grass pixel (yellow part, green grass, pin, frame) at one green-grass "
        "length as PLY or OBJ (chosen by the extension), in mm with z up.",
    )
    parser.add_argument("--length-mm", type=float, required=True,
                        help="green-grass length: height of its highest point above the foundation top (0..15)")
    parser.add_argument("--out", type=Path, required=True, help="output file, .ply or .obj")
    parser.add_argument("--seed", type=int, default=None, help="blade placement seed (default: the design's, 0)")
    parser.add_argument("--parts", default="yellow,green,pin,frame",
                        help="comma-separated parts to write (default: all)")
    parser.add_argument("--ascii", action="store_true", help="write ASCII PLY instead of binary")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the pixel and write the requested parts; return 0."""
    from grasspixel.fileio import check_writable_file
    from grasspixel.pixel import (
        PART_DISPLAY_COLORS,
        PART_NAMES,
        GrassPixelDesign,
        build_pixel,
        write_obj_parts,
        write_ply_parts,
    )

    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".ply", ".obj"):
        raise InputError(f"--out {str(out)!r}: the extension must be .ply or .obj, got {suffix or 'none'!r}")
    check_writable_file(out, "--out")
    names = [name.strip() for name in str(args.parts).split(",") if name.strip()]
    unknown = [name for name in names if name not in PART_NAMES]
    if unknown or not names:
        raise InputError(f"--parts {args.parts!r}: allowed parts are {', '.join(PART_NAMES)}")
    from grasspixel.validation import check_quantity

    check_quantity("length_mm", "--length-mm", args.length_mm)
    design = GrassPixelDesign()
    if args.seed is not None:
        if args.seed < 0:
            raise InputError(f"--seed {args.seed}: must be >= 0")
        design = dataclasses.replace(design, seed=args.seed)
    pixel = build_pixel(design, args.length_mm)
    parts = {name: pixel.parts[name] for name in names}
    if suffix == ".ply":
        write_ply_parts(out, parts, {n: PART_DISPLAY_COLORS[n] for n in names}, binary=not args.ascii)
    else:
        write_obj_parts(out, parts)
    faces = sum(mesh.face_count for mesh in parts.values())
    print(
        f"wrote {out}: {len(parts)} parts ({', '.join(names)}), {faces} triangles; green length "
        f"{pixel.green_length_mm:g} mm, free blade length {pixel.free_length_mm:.3f} mm, "
        f"pin top at {pixel.pin_top_z_mm:.3f} mm"
    )
    return 0
