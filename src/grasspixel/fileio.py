"""Atomic file output: nothing is ever left half-written.

Every writer in grasspixel goes through :func:`atomic_path`, which hands out a temporary name in
the destination folder and renames it onto the final name only when the block succeeds, so that a
crash, ``kill -9`` or a user's mistake never leaves a partial file behind. Inside
:func:`confined_to`, it also refuses a destination that a symbolic link leads out of the output
folder (a ``figures`` link to another place would otherwise be written through, issue 25).
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Iterator

__all__ = [
    "atomic_path",
    "confined_to",
    "check_no_link_out",
    "write_text",
    "write_json",
    "read_toml",
    "check_writable_dir",
    "check_writable_file",
    "remove_stale_temporaries",
]


#: The output folder writes are confined to (:func:`confined_to`) and the option that named it.
_CONFINED: contextvars.ContextVar[tuple[Path, str] | None] = contextvars.ContextVar("grasspixel_confined",
                                                                                    default=None)


def _inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


@contextlib.contextmanager
def confined_to(root: str | os.PathLike, option: str = "--out") -> Iterator[Path]:
    """Within the block, :func:`atomic_path` writes only below ``root`` once links are followed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "out").mkdir(); (d / "out" / "figures").symlink_to(d)
    >>> with confined_to(d / "out", "DIR"):
    ...     write_text(d / "out" / "figures" / "a.txt", "x")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: DIR: figures/a.txt would be written through a symbolic link to ..., outside DIR ...
    """
    token = _CONFINED.set((Path(root).resolve(), option))
    try:
        yield Path(root)
    finally:
        _CONFINED.reset(token)


def _check_confined(final: Path) -> None:
    confined = _CONFINED.get()
    if confined is None:
        return
    root, option = confined
    # The folder is what a link can lead elsewhere: a link at the file itself is replaced by the
    # rename (os.replace), not written through.
    target = final.parent.resolve() / final.name
    if not _inside(target, root):
        from grasspixel.errors import InputError

        try:
            shown = final.absolute().relative_to(root)
        except ValueError:
            shown = final
        raise InputError(f"{option}: {shown} would be written through a symbolic link to {target.parent}, outside "
                         f"{option} ({root}); remove the link or write elsewhere")


def check_no_link_out(root: str | os.PathLike, option: str = "--out") -> None:
    """Before any work: no symbolic link inside the folder ``root`` leads out of it.

    The writers check every destination too (:func:`confined_to`); this check makes the refusal
    come before the work, in one line.
    """
    from grasspixel.errors import InputError

    base = Path(root).resolve()
    for folder, dirs, files in os.walk(base):
        for name in dirs + files:
            entry = Path(folder) / name
            if entry.is_symlink() and not _inside(entry.resolve(), base):
                raise InputError(f"{option} {str(root)!r}: {entry.relative_to(base)} is a symbolic link to "
                                 f"{entry.resolve()}, outside it; outputs are not written through links out of "
                                 f"{option} (remove the link)")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` when the block succeeds.

    Parameters
    ----------
    path
        Final destination. Its folder is created when missing.
    suffix
        Suffix of the temporary file (defaults to that of ``path``, so that libraries which pick
        a format from the extension, such as imageio, still see the right one).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("hello")
    >>> (d / "a.txt").read_text()
    'hello'
    """
    final = Path(path)
    _check_confined(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{final.name}.", suffix=final.suffix if suffix is None else suffix, dir=final.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        # mkstemp creates 0600 files; give results the permissions an ordinary file would get.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _existing_base(path: Path, option: str, shown: Path | None = None) -> Path:
    """The nearest existing folder at or above ``path``; an existing file on the way is an error."""
    from grasspixel.errors import InputError

    shown = path if shown is None else shown

    base = path
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if base.exists() and not base.is_dir():
        if base == shown:
            raise InputError(f"{option} {str(shown)!r}: is a file; expected a folder (created when missing)")
        raise InputError(f"{option} {str(shown)!r}: is below {str(base)!r}, which is a file, not a folder")
    return base


def _probe_writable(folder: Path, path: Path, option: str) -> None:
    """Create and remove a file in ``folder``: the only test that also holds for root, ACLs, read-only mounts."""
    from grasspixel.errors import InputError

    try:
        fd, name = tempfile.mkstemp(prefix=".grasspixel-write-check.", dir=folder)
    except OSError as error:
        raise InputError(
            f"{option} {str(path)!r}: cannot be written ({error.strerror or error} in {str(folder)!r}); "
            "expected a folder this user can write"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def check_writable_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """Check, before any work, that ``path`` is (or can be created as) a folder this process can write.

    Nothing is created: when the folder is missing, its nearest existing parent is checked. Every
    command calls it (and :func:`check_writable_file`) for each output and cache location while
    checking its arguments, so that a bad location costs no render (issue 12).

    Parameters
    ----------
    path
        The folder.
    option
        The option or key that named it, for the message (``"--out"``, ``"--cache"``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        One line: the option, the path and why it cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> check_writable_dir(d / "new" / "deeper") == d / "new" / "deeper"
    True
    >>> _ = (d / "f").write_text("x")
    >>> check_writable_dir(d / "f")
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --out '...f': is a file; expected a folder (created when missing)
    """
    folder = Path(path)
    base = _existing_base(folder, option)
    _probe_writable(base, folder, option)
    return folder


def check_writable_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """Check, before any work, that the file ``path`` can be written (replaced atomically).

    Its folder must be writable (:func:`check_writable_dir`; an atomic write renames a temporary
    file in it) and ``path`` must not be a folder.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> check_writable_file(d / "pixel.ply").name
    'pixel.ply'
    >>> check_writable_file(d)
    Traceback (most recent call last):
    ...
    grasspixel.errors.InputError: --out '...': is a folder; expected a file name
    """
    from grasspixel.errors import InputError

    file = Path(path)
    if file.is_dir():
        raise InputError(f"{option} {str(file)!r}: is a folder; expected a file name")
    base = _existing_base(file.parent, option, shown=file)
    _probe_writable(base, file, option)
    return file


def remove_stale_temporaries(folder: str | os.PathLike, older_than_s: float = 0.0) -> list[Path]:
    """Remove the temporary files :func:`atomic_path` leaves when a process is killed mid-write.

    They are named ``.<final name>.<random><suffix>`` beside the final file; a ``kill -9`` between
    creating one and renaming it leaves it behind. Only files of that pattern directly in
    ``folder`` and its subfolders are removed, and only those older than ``older_than_s`` seconds
    (another process may be writing one right now).

    Returns
    -------
    list of pathlib.Path
        The files removed.
    """
    import time

    root = Path(folder)
    removed: list[Path] = []
    if not root.is_dir():
        return removed
    now = time.time()
    for candidate in root.rglob(".*"):
        if not candidate.is_file() or not _looks_temporary(candidate):
            continue
        with contextlib.suppress(OSError):
            if now - candidate.stat().st_mtime >= older_than_s:
                candidate.unlink()
                removed.append(candidate)
    return removed


def _looks_temporary(path: Path) -> bool:
    """``.<name><suffix>.<8 random characters><suffix>`` (atomic_path's mkstemp) or a write probe.

    Examples
    --------
    >>> _looks_temporary(Path(".lab.csv.k3j_9x2a.csv")), _looks_temporary(Path(".hidden.csv"))
    (True, False)
    """
    import re

    match = re.fullmatch(r"\.(?P<name>.+)\.[A-Za-z0-9_]{8}(?P<suffix>\.[^.]*)?", path.name)
    if match is None:
        return False
    if match["name"] == "grasspixel-write-check" and not match["suffix"]:
        return True
    return bool(match["suffix"]) and match["name"].endswith(match["suffix"])


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | os.PathLike, data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically and return the path."""
    return write_text(path, json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n")


def read_toml(path: str | os.PathLike, kind: str) -> dict[str, Any]:
    """Read a TOML file; a missing file, a wrong encoding or a syntax error is one :class:`ConfigError` line.

    TOML is UTF-8 (TOML 1.0); a UTF-8 byte-order mark is accepted and dropped, as the CSV reader
    does. A file in UTF-16 (it starts with a byte-order mark or has NUL bytes), in another 8-bit
    encoding such as Latin-1, or a binary file (an image given by mistake) is refused with a line
    that says so, not a traceback.

    ``kind`` names the file in messages ("experiment file", "photo session file").
    """
    from grasspixel.errors import ConfigError

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    file = Path(path)
    try:
        data = file.read_bytes()
    except OSError as error:
        raise ConfigError(f"{file}: cannot read the {kind} ({error.strerror})") from None
    text = _decode_toml(data, file, kind)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{file}: not valid TOML ({error})") from None


def _decode_toml(data: bytes, file: Path, kind: str) -> str:
    """The text of a TOML file's bytes (UTF-8, an optional BOM dropped), or one ConfigError line."""
    import codecs

    from grasspixel.errors import ConfigError

    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    elif data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE, codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE)):
        raise ConfigError(f"{file}: the {kind} is UTF-16 or UTF-32 encoded; TOML must be UTF-8 "
                          "(save it as UTF-8 in your editor)")
    if b"\x00" in data:
        raise ConfigError(f"{file}: the {kind} is a binary file (it holds NUL bytes), not TOML text; "
                          "expected a UTF-8 TOML file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(
            f"{file}: the {kind} is not UTF-8 (byte 0x{data[error.start]:02x} at offset {error.start}: "
            "Latin-1 or another 8-bit encoding, or not a text file); TOML must be UTF-8"
        ) from None
