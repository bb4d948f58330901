"""The results directory of a run: written in a staging folder, swapped in whole, one run only.

A run writes a dozen tables, a manifest, the window images and the report. Written in place, a
kill or a failed write part-way left new tables beside the previous run's manifest and report, and
``grasspixel report`` then built a report of two runs with exit 0. So a run writes everything into
a staging folder beside the results directory (``.<name>.staging-<run id>``), and only when every
file is written is the staging folder swapped in: the old directory is renamed aside
(``.<name>.old-<run id>``), the staging folder renamed onto the results directory, the old one
removed. At every moment the results directory is either the previous run or the new one, never a
mix. Every run has a ``run_id`` (in ``manifest.json``).

What a kill leaves behind (a staging folder, a renamed-aside old directory, temporary files of the
atomic writers) is cleaned up by :func:`clean_up_interrupted` at the start of the next run; a kill
between the two renames of the swap leaves the new run complete in the staging folder and the old
one aside, and the clean-up finishes the swap.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from pathlib import Path
from typing import Iterator

from grasspixel.errors import ConfigError

__all__ = ["new_run_id", "staged_results", "clean_up_interrupted", "STAGING_TAG", "OLD_TAG", "COMPLETE_MARK"]

#: Name parts of the folders beside the results directory.
STAGING_TAG = "staging"
OLD_TAG = "old"
#: File written into a staging folder once every result is in it (a complete run waiting for its swap).
COMPLETE_MARK = ".complete"


def new_run_id() -> str:
    """A fresh run id (32 hex digits)."""
    return uuid.uuid4().hex


def _sibling(out: Path, tag: str, run_id: str) -> Path:
    # the process id lets a later run tell a folder of a run still going from a killed one's
    return out.parent / f".{out.name}.{tag}-{os.getpid()}-{run_id}"


def _alive(folder: Path) -> bool:
    """Whether the process that made ``folder`` (its name's pid) still runs (never this process)."""
    try:
        pid = int(folder.name.rsplit("-", 2)[-2])
    except (ValueError, IndexError):
        return False
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _siblings(out: Path, tag: str) -> list[Path]:
    """Folders of ``tag`` beside ``out`` left by processes that no longer run."""
    if not out.parent.is_dir():
        return []
    return sorted(p for p in out.parent.glob(f".{out.name}.{tag}-*") if p.is_dir() and not _alive(p))


def clean_up_interrupted(out: str | os.PathLike) -> list[str]:
    """Remove (or finish) what an interrupted run left beside and inside ``out``; say what was done.

    - a staging folder marked complete while ``out`` is missing: the swap was interrupted after the
      old directory was moved aside; it is renamed onto ``out`` (the newest one wins);
    - any other staging folder: an unfinished run, removed;
    - an old directory moved aside: removed when ``out`` exists, else renamed back;
    - temporary files of the atomic writers inside ``out``: removed.

    Returns
    -------
    list of str
        One sentence per thing done (empty when there was nothing to clean).
    """
    from grasspixel.fileio import remove_stale_temporaries

    out = Path(out)
    done: list[str] = []
    staging = _siblings(out, STAGING_TAG)
    complete = [p for p in staging if (p / COMPLETE_MARK).is_file()]
    if not out.exists() and complete:
        newest = max(complete, key=lambda p: (p / COMPLETE_MARK).stat().st_mtime)
        os.replace(newest, out)
        (out / COMPLETE_MARK).unlink(missing_ok=True)
        done.append(f"finished the interrupted swap of a complete run into {out}")
    for folder in _siblings(out, STAGING_TAG):
        shutil.rmtree(folder, ignore_errors=True)
        done.append(f"removed the unfinished run {folder.name}")
    for folder in _siblings(out, OLD_TAG):
        if out.exists():
            shutil.rmtree(folder, ignore_errors=True)
            done.append(f"removed the previous run set aside in {folder.name}")
        else:
            os.replace(folder, out)
            done.append(f"restored the previous run into {out}")
    if out.is_dir():
        removed = remove_stale_temporaries(out)
        if removed:
            done.append(f"removed {len(removed)} temporary file(s) of an interrupted write in {out}")
    return done


@contextlib.contextmanager
def staged_results(out: str | os.PathLike, run_id: str) -> Iterator[Path]:
    """Yield a staging folder for a run's files; swap it onto ``out`` when the block succeeds.

    On an exception the staging folder is removed and ``out`` is left as it was.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "results"
    >>> with staged_results(out, "a") as folder:
    ...     _ = (folder / "lab.csv").write_text("first")
    >>> with staged_results(out, "b") as folder:
    ...     _ = (folder / "manifest.json").write_text("second")
    >>> sorted(p.name for p in out.iterdir()), sorted(p.name for p in out.parent.iterdir())
    (['manifest.json'], ['results'])
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output: {str(out)!r} exists and is not a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = _sibling(out, STAGING_TAG, run_id)
    staging.mkdir()
    try:
        yield staging
        (staging / COMPLETE_MARK).write_text(run_id + "\n")
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    old = _sibling(out, OLD_TAG, run_id)
    if out.exists():
        os.replace(out, old)
    os.replace(staging, out)
    (out / COMPLETE_MARK).unlink(missing_ok=True)
    shutil.rmtree(old, ignore_errors=True)
