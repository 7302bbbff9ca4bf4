"""Bounded reading of input files: regular files only, with a size cap.

Every file symbarrier reads (model, network, template, batch, certificate, SMT-LIB) goes
through :func:`read_file_bytes` or :func:`read_text_file`, so ``/dev/zero``, ``/dev/stdin``,
a FIFO or a directory is refused with a :class:`~symbarrier.errors.ModelFileError` instead of
blocking forever or reading unbounded memory.  The file is opened non-blocking (a FIFO with no
writer cannot stall ``open``) and checked with ``fstat`` on the open descriptor, so swapping
the path between the check and the read changes nothing.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ModelFileError

MiB = 1 << 20
#: size caps (bytes): YAML/JSON documents, network YAML/JSON, binary .npz networks
MAX_TEXT_BYTES = 8 * MiB
MAX_NETWORK_TEXT_BYTES = 64 * MiB
MAX_BINARY_BYTES = 1024 * MiB


def _size_text(n: int) -> str:
    return f"{n / MiB:g} MiB" if n >= MiB else f"{n} bytes"


def read_file_bytes(path: str | Path, what: str = "file", max_bytes: int = MAX_TEXT_BYTES,
                    hint: str = "") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    Raises :class:`ModelFileError` (naming ``path`` and ``what``) when the file is missing,
    is not a regular file, is larger than ``max_bytes``, or cannot be read.  ``hint`` is
    appended to the not-found message (e.g. where relative paths are resolved from).
    """
    file = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(file, flags)
    except FileNotFoundError as err:
        raise ModelFileError(f"{what} not found; check the path{hint}", file=file) from err
    except IsADirectoryError as err:
        raise ModelFileError(f"{what} is a directory, not a file", file=file) from err
    except OSError as err:
        raise ModelFileError(f"cannot open {what}: {err.strerror or err}", file=file) from err
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = ("a directory" if stat.S_ISDIR(info.st_mode) else
                    "a FIFO (named pipe)" if stat.S_ISFIFO(info.st_mode) else
                    "a character device" if stat.S_ISCHR(info.st_mode) else
                    "a block device" if stat.S_ISBLK(info.st_mode) else
                    "a socket" if stat.S_ISSOCK(info.st_mode) else "not a regular file")
            raise ModelFileError(f"{what} is {kind}; symbarrier reads only regular files",
                                 file=file)
        if info.st_size > max_bytes:
            raise ModelFileError(f"{what} is {_size_text(info.st_size)}, larger than the "
                                 f"limit of {_size_text(max_bytes)}", file=file)
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:   # the file grew while we read it
                raise ModelFileError(f"{what} is larger than the limit of "
                                     f"{_size_text(max_bytes)}", file=file)
        return b"".join(chunks)
    except OSError as err:
        raise ModelFileError(f"cannot read {what}: {err.strerror or err}", file=file) from err
    finally:
        os.close(fd)


def read_text_file(path: str | Path, what: str = "file", max_bytes: int = MAX_TEXT_BYTES,
                   hint: str = "") -> str:
    """:func:`read_file_bytes` decoded as UTF-8, with universal newlines (like
    ``Path.read_text``: ``\\r\\n`` and ``\\r`` become ``\\n``)."""
    data = read_file_bytes(path, what, max_bytes, hint)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ModelFileError(f"cannot read {what}: it is not UTF-8 text ({err})",
                             file=str(path)) from err
    return text.replace("\r\n", "\n").replace("\r", "\n")
