"""Checks of the files symbarrier writes, made before any work: a path that ends in a
separator or names a folder, a missing parent folder, or (for numpy archives) a name that
numpy would silently extend is a :class:`~symbarrier.errors.UsageError` naming the option."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import UsageError


def check_output_file(path: str | Path, option: str, suffix: str | None = None,
                      key: str | None = None) -> Path:
    """:func:`_check_output_file`, with an operating-system error while looking at the path
    (a name too long, a permission) a :class:`UsageError` naming the option too."""
    try:
        return _check_output_file(path, option, suffix, key)
    except OSError as err:
        raise UsageError(f"{option} {path}: {err.strerror or err}",
                         key=key or option.lstrip("-")) from err


def _check_output_file(path: str | Path, option: str, suffix: str | None = None,
                       key: str | None = None) -> Path:
    """``path`` as a :class:`Path` that a file can be written to: not ending in a separator,
    not an existing folder, its parent folder existing, and ending in ``suffix`` (exactly:
    ``numpy.savez`` appends ``.npz`` to any other name) when one is given."""
    key = key or option.lstrip("-")
    if not isinstance(path, (str, os.PathLike)):
        raise UsageError(f"{option}: expected a file path, got {type(path).__name__}", key=key)
    text = os.fspath(path)
    if isinstance(text, bytes):
        raise UsageError(f"{option}: expected a str or Path, got bytes", key=key)
    _check_text(text, option, key, "file")
    if text.endswith(("/", os.sep)) or Path(text).is_dir():
        raise UsageError(f"{option} {text}: names a folder; give a file name"
                         + (f" ending in {suffix}" if suffix else ""), key=key)
    if suffix is not None and not text.endswith(suffix):
        raise UsageError(f"{option} {text}: the file name must end in {suffix} (numpy "
                         f"would write {text}{suffix} instead)", key=key)
    parent = Path(text).parent
    if parent.exists() and not parent.is_dir():
        raise UsageError(f"{option} {text}: {parent} is a file, not a folder", key=key)
    if not parent.is_dir():
        raise UsageError(f"{option} {text}: the folder {parent} does not exist; create it "
                         "first", key=key)
    return Path(text)


def _check_text(text: str, option: str, key: str, what: str) -> None:
    """An empty name or one with a NUL byte (which no file system takes) is refused."""
    if not text:
        raise UsageError(f"{option}: empty {what} name", key=key)
    if "\0" in text:
        raise UsageError(f"{option} {text!r}: the name contains a NUL byte", key=key)


def check_distinct(paths: list[tuple[str, str, str | Path | None]],
                   inputs: tuple[str | Path | None, ...] = (), smt2_files: tuple[str, ...] = (
                       "lie.smt2", "initial.smt2", "unsafe.smt2", "faces.smt2")) -> None:
    """The output paths ``(label, key, path)`` (``path`` ``None``: not given) name different
    files (after ``..`` and symbolic links are resolved), none of them an input file, and no
    file is one that an ``smt2_dir`` output (key ``smt2_dir``) will write."""
    seen: dict[str, str] = {}
    sources = {_real(p) for p in inputs} - {None}
    for label, key, path in paths:
        real = _real(path)
        if real is None:
            continue           # not given, or refused with its own message by the checks
        if real in seen:
            raise UsageError(f"{seen[real]} and {label} name the same path {path}: one would "
                             "overwrite the other", key=key)
        if real in sources:
            raise UsageError(f"{label} {path}: is an input file of this run; writing it "
                             "would destroy it", key=key)
        seen[real] = label
    written = {os.path.join(real, name): label for label, key, path in paths
               if key == "smt2_dir" and (real := _real(path)) is not None for name in smt2_files}
    for label, key, path in paths:      # an output that the smt2 export would overwrite
        real = _real(path)
        if real in written:
            raise UsageError(f"{label} {path}: {written[real]} writes a file of that name; "
                             "one would overwrite the other", key=key)


def _real(path) -> str | None:
    if path is None or not isinstance(path, (str, os.PathLike)):
        return None
    text = os.fspath(path)
    if not isinstance(text, str) or not text or "\0" in text:
        return None
    try:
        return os.path.realpath(text)
    except (OSError, ValueError):
        return None


def check_output_dir(path: str | Path, option: str, key: str | None = None) -> Path:
    """:func:`_check_output_dir`, operating-system errors as in :func:`check_output_file`."""
    try:
        return _check_output_dir(path, option, key)
    except OSError as err:
        raise UsageError(f"{option} {path}: {err.strerror or err}",
                         key=key or option.lstrip("-")) from err


def _check_output_dir(path: str | Path, option: str, key: str | None = None) -> Path:
    """``path`` as a :class:`Path` of a folder that files can be written into: an existing
    folder, or a new one whose nearest existing ancestor is a writable folder (it is created
    when the files are written).  An existing file of that name is an error."""
    key = key or option.lstrip("-")
    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes):
        raise UsageError(f"{option}: expected a folder path (str or Path), got "
                         f"{type(path).__name__}", key=key)
    text = os.fspath(path)
    _check_text(text, option, key, "folder")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {text}: is a file, not a folder; give a folder name",
                         key=key)
    ancestor = p if p.exists() else next((a for a in p.absolute().parents if a.exists()), None)
    if ancestor is None or not ancestor.is_dir() or not os.access(ancestor, os.W_OK):
        raise UsageError(f"{option} {text}: cannot create files under {ancestor}; give a "
                         "folder you can write to", key=key)
    return p
