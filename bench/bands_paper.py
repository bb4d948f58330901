"""A sensitivity study's bands against the paper's real data (issue 24, "Checks against the paper").

Reads a study's ``bands.csv`` (``grasspixel sensitivity EXPERIMENT.toml --out DIR``) and reports,
level by level, without tuning anything:

- at Table 4's viewpoint (classroom, 3 m, 0 deg): whether the band of the chosen length contains the
  real list of that level (``contains``) and whether it meets it at all (``meets``);
- at (2 m, 0 deg) in both rooms: whether the band contains the paper's own CG choice L_cg_n
  (Section 5.3.2: booth 0, 6.75, 10.50, 12.75, 15.00 mm; classroom 0, 9.00, 11.25, 12.75, 15.00 mm).

Usage::

    python bench/bands_paper.py DIR/bands.csv

Prints one JSON document and a readable line per viewpoint.
"""

from __future__ import annotations

import argparse
import json


def _level(output: str) -> int | None:
    return int(output[len("level_"):-len("_mm")]) if output.startswith("level_") and output.endswith("_mm") else None


def check(bands: list) -> list[dict]:
    """One record per level of every viewpoint of ``bands`` that the paper has data for."""
    from grasspixel.mapping.shape import PAPER_CG_CHOICES_MM, TABLE4_REAL_LISTS_MM, TABLE4_VIEW

    out = []
    for band in bands:
        level, key = _level(band.output), (band.environment, float(band.distance_m), float(band.angle_deg))
        if level is None:
            continue
        record = {"environment": key[0], "distance_m": key[1], "angle_deg": key[2], "level": level,
                  "nominal_mm": band.nominal, "band_low_mm": band.low, "band_high_mm": band.high,
                  "samples": band.samples}
        if key == TABLE4_VIEW and level in TABLE4_REAL_LISTS_MM:
            real = TABLE4_REAL_LISTS_MM[level]
            record.update(paper="Table 4 real list", paper_mm=list(real),
                          contains=band.low <= min(real) and max(real) <= band.high,
                          meets=any(band.low <= v <= band.high for v in real),
                          nominal_in_real_list=any(abs(band.nominal - v) < 1e-6 for v in real))
        elif key in PAPER_CG_CHOICES_MM:
            choice = PAPER_CG_CHOICES_MM[key][level]
            record.update(paper="Section 5.3.2 CG choice", paper_mm=[choice],
                          contains=band.low <= choice <= band.high, nominal_equals=abs(band.nominal - choice) < 1e-6)
        else:
            continue
        out.append(record)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bands", help="a study's bands.csv")
    args = parser.parse_args()
    from grasspixel.tables import read_band_table

    records = check(read_band_table(args.bands))
    print(json.dumps(records, indent=2))
    views = sorted({(r["environment"], r["distance_m"], r["angle_deg"]) for r in records})
    for view in views:
        mine = [r for r in records if (r["environment"], r["distance_m"], r["angle_deg"]) == view]
        cells = "; ".join(f"level {r['level']}: {r['nominal_mm']:.2f} in {r['band_low_mm']:.2f} - {r['band_high_mm']:.2f}"
                          f" vs paper {', '.join(f'{v:.2f}' for v in r['paper_mm'])}: "
                          f"{'contains' if r['contains'] else 'does not contain'}" for r in mine)
        print(f"{view[0]}, {view[1]:g} m, {view[2]:g} deg: {cells}")
    if not records:
        print("no viewpoint of the paper's data in this bands.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
