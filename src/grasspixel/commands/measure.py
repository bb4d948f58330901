"""``grasspixel measure SESSION.toml --out DIR``: real photos to the Lab and chart tables (Section 3.3).

Reads a photo session file (see ``docs/photos.md``), measures every photo exactly as the renders
are measured (chart patches, drift correction to the 0 mm photo's chart, crop mean, L*a*b*) and
writes into DIR:

- ``lab.csv``: ``environment, distance_m, angle_deg, length_mm, L, a, b``;
- ``chart.csv``: ``environment, distance_m, angle_deg, patch_id, R, G, B`` (linear ACEScg means of the
  chart in each viewpoint's reference photo, the target of the renders' colour correction);
- ``contact_sheet.png``: every photo with its crop window and patch sample areas drawn on it.

Nothing is written when any photo or setting is wrong: everything is measured first.
"""

from __future__ import annotations

from grasspixel.commands._options import add_renamed_option

import argparse
from pathlib import Path

from grasspixel.commands._options import add_progress_option

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "measure", help="measure real photos (session TOML) into lab.csv, chart.csv and a contact sheet",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("session", help="photo session file (TOML)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--no-contact-sheet", action="store_true", help="skip the contact sheet PNG")
    add_renamed_option(parser, "--thumbnail-width-px", "--thumbnail-width", dest="thumbnail_width", type=int,
                       default=480, help="contact-sheet thumbnail width in px (default 480)")
    add_progress_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from grasspixel.errors import InputError
    from grasspixel.fileio import check_writable_dir
    from grasspixel.photos.contact_sheet import sheet_entry, write_contact_sheet
    from grasspixel.photos.session import load_session, measure_session
    from grasspixel.tables import write_chart_table, write_lab_table

    if args.thumbnail_width < 32:
        raise InputError(f"--thumbnail-width-px: {args.thumbnail_width!r} must be >= 32 px")
    check_writable_dir(args.out, "--out")
    session = load_session(args.session)
    console = Console(stderr=True)
    rows: dict[str, list] = {}
    sheet = not args.no_contact_sheet

    with Progress(console=console, transient=True, disable=args.no_progress) as progress:
        task = progress.add_task("measuring photos", total=session.photo_count)

        def on_photo(viewpoint, photo, image, measured) -> None:
            if sheet:
                exposure = measured.exposure
                gain = exposure.target_level / exposure.level if exposure.level > 0 else 1.0
                title = f"{photo.length_mm:g} mm  {exposure.exposure_ev:+.1f} EV"
                title += "  reference" if measured.correction is None else f"  drift dE {measured.drift_delta_e:.2f}"
                rows.setdefault(viewpoint.key, []).append(
                    (photo.length_mm, sheet_entry(
                        title, image, measured.crop, measured.patches.sample_polygons_px,
                        measured.patches.flagged, gain=gain, max_width=args.thumbnail_width,
                    ))
                )
            progress.advance(task)

        measurement = measure_session(session, on_photo)

    # Build every table entry (which validates it) before the first file is written.
    series, charts = measurement.lab_series(), measurement.charts()
    out = Path(args.out)
    lab_path = write_lab_table(out / "lab.csv", series)
    chart_path = write_chart_table(out / "chart.csv", charts)
    written = [lab_path, chart_path]
    if sheet:
        ordered = [[entry for _, entry in sorted(rows[v.key], key=lambda item: item[0])]
                   for v in session.viewpoints]
        titles = [v.describe() for v in session.viewpoints]
        written.append(write_contact_sheet(out / "contact_sheet.png", ordered, titles, title=session.name))
    for warning in measurement.warnings:
        console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
    for viewpoint in measurement.viewpoints:
        drift = [p.drift_delta_e for p in viewpoint.photos if p.correction is not None]
        worst = f", drift fit dE00 up to {max(drift):.2f}" if drift else ""
        card = f"; gray card {viewpoint.gray_card.exposure_ev:+.2f} EV" if viewpoint.gray_card else ""
        print(f"{viewpoint.spec.describe()}: {len(viewpoint.photos)} photos{worst}{card}")
    for path in written:
        print(f"wrote {path}")
    return 0
