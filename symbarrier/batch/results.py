"""The results of a batch: a JSON-lines file, one line per finished job, and its certificates.

Crash safety.  Only the parent process writes the file.  During a run every record is one
``os.write`` on a descriptor opened with ``O_APPEND``, followed by ``fsync``, so a crash never
leaves half a line behind a complete one; :func:`read_results` skips (and reports) a malformed
line, e.g. the last line of a file whose disk filled up.

Retries.  A re-run job (``--resume`` of a dead worker, ``--retry-failed``,
``--retry-timeouts``) is appended like any other job, so a crash mid-run loses nothing; the
*last* record of an id is the one that counts.  When the run ends, :meth:`ResultsFile.settle`
gives every id one line again: the last record of the id takes the place of its first line
and the id's other lines are dropped; every other line stays byte for byte, in order.  The
new file is written beside the old one, fsynced and renamed over it (``os.replace``), so a
crash leaves either the old file (with the appended records, settled by the next run) or the
new one.  A lock on the certificate folder keeps a second batch from writing the same file.

Certificates go next to the results: ``results.certs/<id>.json``.
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

from ..errors import UsageError

log = logging.getLogger(__name__)
__all__ = ["ResultsFile", "read_results", "certs_dir", "make_record", "write_certificate"]


def certs_dir(out: str | Path) -> Path:
    """The certificate folder next to a results file: ``results.jsonl -> results.certs``."""
    out = Path(out)
    return out.with_name(out.stem + ".certs") if out.suffix else out.with_name(out.name + ".certs")


def make_record(job: dict, outcome: dict, certificate: str | None) -> dict:
    """The JSON line of one finished job."""
    cert = outcome.get("certificate") or {}
    versions = cert.get("versions")
    if not versions:
        from .. import __version__
        versions = {"symbarrier": __version__}
    return {
        "id": job["id"], "model": job["display"], "seed": job["seed"],
        "options": job["options"], "status": outcome["status"],
        "reason": outcome.get("reason"), "message": outcome.get("message"),
        "level": cert.get("level"), "iterations": cert.get("iterations"),
        "timings": cert.get("timings"), "certificate": certificate,
        "versions": versions,
        "worker": {"host": outcome.get("host"), "pid": outcome.get("pid")},
        "wall_s": outcome.get("wall_s"), "cpu_s": outcome.get("cpu_s"),
        "started": outcome.get("started"), "finished": round(time.time(), 3),
    }


#: the statuses :func:`make_record` writes; a line with any other status is malformed
RECORD_STATUSES = ("safe", "unsafe", "unknown", "error", "timeout")


def _parse(raw: bytes) -> dict | None:
    """The record on one line, or None if the line is not a JSON object with a string id."""
    try:
        rec = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    if not (isinstance(rec, dict) and isinstance(rec.get("id"), str)):
        return None
    if rec.get("status") not in RECORD_STATUSES:
        return None          # not a status this tool writes: treated as no record (re-run)
    return rec


def read_results(path: str | Path) -> tuple[list[dict], list[int]]:
    """Read a results file: ``(records, malformed line numbers)`` (1-based), in file order.

    An id may appear more than once (a retry appended after a crash); the last one counts.
    """
    path = Path(path)
    if not path.exists():
        return [], []
    records, bad = [], []
    with open(path, "rb") as fh:
        for n, raw in enumerate(fh, 1):
            if not raw.strip():
                continue
            rec = _parse(raw)
            if rec is None:
                bad.append(n)
            else:
                records.append(rec)
    return records, bad


def settled_lines(lines: list[bytes]) -> list[bytes] | None:
    """One line per id: the id's last record at the place of its first; None if no id repeats.

    Lines that are blank, malformed or of an id seen once are returned unchanged, in order.
    """
    ids = [(rec["id"] if (rec := _parse(line)) is not None else None) if line.strip() else None
           for line in lines]
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    for i, jid in enumerate(ids):
        if jid is not None:
            first.setdefault(jid, i)
            last[jid] = i
    repeated = {j for j in first if first[j] != last[j]}
    if not repeated:
        return None
    out = []
    for i, (line, jid) in enumerate(zip(lines, ids)):
        if jid not in repeated:
            out.append(line)
        elif i == first[jid]:
            new = lines[last[jid]]
            out.append(new if new.endswith(b"\n") else new + b"\n")
    return out


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:                   # e.g. a platform that cannot open folders
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class ResultsFile:
    """The results JSON-lines file: atomic appends, tolerant reads, atomic settling."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        self._lock_fd: int | None = None

    def read(self) -> tuple[list[dict], list[int]]:
        """``(records, malformed_line_numbers)``; a missing file is empty."""
        return read_results(self.path)

    def lock(self) -> None:
        """Take the batch lock (an ``flock`` on the certificate folder) for this process.

        Raises UsageError when another batch holds it: two batches appending to one file
        would run the same jobs twice, and a settle would drop the other one's records.
        """
        try:
            import fcntl
        except ImportError:           # no flock on this platform: run unlocked
            return
        folder = certs_dir(self.path)
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            raise UsageError(f"another `symbarrier batch` is writing to {self.path} (its "
                             f"folder {folder} is locked); wait for it to finish, or choose "
                             f"another --out") from err
        self._lock_fd = fd

    def unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)           # closing the descriptor releases the flock
            self._lock_fd = None

    def open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        size = os.fstat(self._fd).st_size
        if size:                      # a torn last line: terminate it so ours starts clean
            with open(self.path, "rb") as fh:
                fh.seek(size - 1)
                if fh.read(1) != b"\n":
                    os.write(self._fd, b"\n")

    def append(self, record: dict) -> None:
        """Write one record as one line with a single ``os.write``, then ``fsync``."""
        if self._fd is None:
            self.open()
        data = (json.dumps(record, allow_nan=True, separators=(", ", ": ")) + "\n").encode()
        written = os.write(self._fd, data)
        if written != len(data):      # never seen on a regular file; keep the line whole
            raise OSError(f"short write to {self.path} ({written} of {len(data)} bytes)")
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def settle(self) -> bool:
        """Rewrite the file with one line per id (:func:`settled_lines`), atomically.

        Returns True if the file changed; a file without a repeated id is not touched.
        """
        if self._fd is not None:
            raise RuntimeError("settle() needs the results file closed")
        if not self.path.exists():
            return False
        with open(self.path, "rb") as fh:
            new = settled_lines(fh.readlines())
        if new is None:
            return False
        target = Path(os.path.realpath(self.path))        # a symlinked --out stays a link
        tmp = target.with_name(f".{target.name}.settle{os.getpid()}.tmp")
        try:
            with open(tmp, "wb") as fh:
                fh.writelines(new)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, target.stat().st_mode & 0o7777)
            os.replace(tmp, target)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(target.parent)
        log.info("settled %s: retried records replace their earlier lines", self.path)
        return True


def write_certificate(folder: Path, job_id: str, cert: dict) -> Path:
    """Write ``folder/<job_id>.json`` atomically (temp file + rename)."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{job_id}.json"
    tmp = folder / f".{job_id}.json.tmp{os.getpid()}"
    tmp.write_text(json.dumps(cert, indent=1) + "\n")
    os.replace(tmp, target)
    return target
