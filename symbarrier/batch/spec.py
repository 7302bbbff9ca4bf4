"""Batch files (``symbarrier-batch: 1``) -> a list of jobs.

A batch crosses model files (paths or globs, relative to the batch file) with seeds and
option overrides; every row of the cross product is one :class:`Job`::

    symbarrier-batch: 1
    name: dubins-sizes                      # optional
    description: every Dubins network, 3 seeds, two templates
    models:
      - ../models/dubins/dubins_tanh_expr.yaml
      - ../models/dubins/dubins_tansig_*.yaml          # a glob (*, ?, [...], **)
    seeds: {range: [0, 3]}                  # or a list [0, 1, 7], or one integer; default [0]
    options:                                # override mappings (synthesis: names); default [{}]
      - {lie_region: domain}
      - {template: quartic, verifier_budget: {seconds: 30}}
    timeout: 600                            # optional per-job limit in seconds

The job id is the first 12 hex digits of a SHA-256 over the model file's bytes (plus the
bytes of the network file it names, so a retrained controller is a new job), the override
mapping (canonical JSON) and the seed: re-reading the same batch gives the same ids, and a
job keeps its id when the batch file is reordered or extended.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ModelFileError
from ..model.yamlio import KeyPath, YamlDoc

__all__ = ["Batch", "Job", "load_batch", "job_id", "model_fingerprint", "network_path",
           "FORMAT_KEY", "FORMAT_VERSION"]

FORMAT_KEY = "symbarrier-batch"
FORMAT_VERSION = 1
TOP_KEYS = (FORMAT_KEY, "name", "description", "models", "seeds", "options", "timeout")
_GLOB_CHARS = set("*?[")


@dataclass(frozen=True)
class Job:
    """One verification run: a model file, one seed and one override mapping."""

    id: str
    model: str                       # absolute path, used by the worker
    display: str                     # the path as shown in results (relative to cwd if under it)
    seed: int
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The model file's name without ``.yaml`` (the summary groups by it)."""
        return Path(self.model).stem

    def to_dict(self) -> dict[str, Any]:
        """The picklable / JSON form a worker receives."""
        return {"id": self.id, "model": self.model, "display": self.display,
                "seed": self.seed, "options": self.options}


@dataclass(frozen=True)
class Batch:
    """A validated batch file."""

    path: str
    name: str
    description: str
    models: tuple[str, ...]
    seeds: tuple[int, ...]
    options: tuple[dict[str, Any], ...]
    timeout: float | None
    jobs: tuple[Job, ...]


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def network_path(model: Path, text: bytes | None = None) -> Path | None:
    """The network file a model names under ``controller.network`` (None if none/unreadable)."""
    import yaml
    try:
        text = Path(model).read_bytes() if text is None else text
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        net = data["controller"]["network"]
    except Exception:  # noqa: BLE001  (a broken model fails later, as a job error)
        return None
    return (Path(model).parent / net) if isinstance(net, str) else None


def model_fingerprint(path: str | Path) -> str:
    """SHA-256 of a model file's bytes and of the network file it references (if any)."""
    path = Path(path)
    text = path.read_bytes()
    h = hashlib.sha256(b"model\0" + text)
    net = network_path(path, text)
    if net is not None and net.is_file():
        h.update(b"\0network\0" + net.read_bytes())
    return h.hexdigest()


def job_id(fingerprint: str, options: Mapping[str, Any], seed: int) -> str:
    """The stable short id of one job (12 hex digits)."""
    payload = f"symbarrier-batch-job/1\0{fingerprint}\0{_canonical(dict(options))}\0{int(seed)}"
    return hashlib.sha256(payload.encode()).hexdigest()[:12]


def _model_options(model: Path):
    """``(SynthesisOptions, number of states)`` of a model file's own ``synthesis:`` block,
    or None when the file does not read or its block is invalid (its jobs report that)."""
    from ..options import InFile, validate_options
    try:
        doc = YamlDoc(model, "model file")
        data = doc.data if isinstance(doc.data, Mapping) else {}
        states = data.get("states")
        n_states = len(states) if isinstance(states, list) else None
        return validate_options(data.get("synthesis"), source=InFile(doc, ("synthesis",)),
                                n_states=n_states), n_states
    except ModelFileError:
        return None


def _display(path: Path) -> str:
    try:
        rel = path.relative_to(Path.cwd().resolve())
    except ValueError:
        return str(path)
    return rel.as_posix()


class _BatchLoader:
    def __init__(self, path: str | Path) -> None:
        self.doc = YamlDoc(path, "batch file")
        self.doc.version(FORMAT_KEY, FORMAT_VERSION)
        self.data = self.doc.mapping(self.doc.data, (), TOP_KEYS, ("models",))
        self.base = Path(path).resolve().parent

    def models(self) -> list[Path]:
        d, raw = self.doc, self.data["models"]
        if isinstance(raw, str):
            raw = [raw]
        if not isinstance(raw, list) or not raw:
            raise d.error("expected a non-empty list of model files or globs, "
                          "e.g. [models/a.yaml, models/dubins/*.yaml]", ("models",))
        out: list[Path] = []
        for i, item in enumerate(raw):
            where = ("models", i)
            if not isinstance(item, str) or not item.strip():
                raise d.error(f"expected a model path or glob (a string), got {item!r}", where)
            pattern = os.path.expanduser(item.strip())
            full = Path(pattern) if os.path.isabs(pattern) else self.base / pattern
            if _GLOB_CHARS & set(pattern):
                hits = sorted(Path(p).resolve() for p in glob.glob(str(full), recursive=True)
                              if Path(p).is_file())
                if not hits:
                    raise d.error(f"glob '{item}' matches no file (searched relative to "
                                  f"{self.base})", where)
                out.extend(hits)
            else:
                if not full.is_file():
                    raise d.error(f"model file '{item}' not found (paths are relative to "
                                  f"the batch file's folder {self.base})", where)
                out.append(full.resolve())
        seen: set[Path] = set()
        return [p for p in out if not (p in seen or seen.add(p))]

    def seeds(self) -> list[int]:
        d, raw = self.doc, self.data.get("seeds", [0])
        path: KeyPath = ("seeds",)
        if isinstance(raw, Mapping):
            d.mapping(raw, path, ("range",), ("range",))
            r = raw["range"]
            if (not isinstance(r, list) or len(r) not in (2, 3)
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in r)):
                raise d.error("expected {range: [start, stop]} (or [start, stop, step]) with "
                              "integers; stop is excluded, as in Python", (*path, "range"))
            if len(r) == 3 and r[2] == 0:
                raise d.error("range step must not be 0", (*path, "range"))
            seeds = list(range(*r))
            if not seeds:
                raise d.error(f"range {r} is empty (stop is excluded)", (*path, "range"))
        else:
            seeds = [raw] if isinstance(raw, int) and not isinstance(raw, bool) else raw
            if not isinstance(seeds, list) or not seeds:
                raise d.error("expected a list of seeds [0, 1, ...], one integer, or "
                              "{range: [start, stop]}", path)
            for i, s in enumerate(seeds):
                if not isinstance(s, int) or isinstance(s, bool):
                    raise d.error(f"a seed must be an integer, got {s!r}", (*path, i))
            if len(set(seeds)) != len(seeds):
                dup = next(s for s in seeds if seeds.count(s) > 1)
                raise d.error(f"seed {dup} is listed twice", path)
        bad = [s for s in seeds if s < 0]
        if bad:
            raise d.error(f"seeds must be >= 0, got {bad[0]}", path)
        return seeds

    def options(self) -> list[dict[str, Any]]:
        """The override mappings, each option checked on its own by the options validator
        (names, types, ranges); :meth:`check_with_models` then checks them with each model."""
        d, raw = self.doc, self.data.get("options", [{}])
        if raw is None:
            raw = [{}]
        if isinstance(raw, Mapping):
            raw = [raw]
        if not isinstance(raw, list) or not raw:
            raise d.error("expected a list of override mappings, e.g. [{}, {template: quartic}]"
                          " ({} runs the model's own synthesis: options)", ("options",))
        from ..options import InFile, check_values
        out = []
        for i, item in enumerate(raw):
            where = ("options", i)
            if item is None:
                item = {}
            if not isinstance(item, Mapping):
                raise d.error(f"expected a mapping of synthesis options, got "
                              f"{type(item).__name__}", where)
            check_values(dict(item), source=InFile(d, where))
            try:
                _canonical(item)
            except (TypeError, ValueError) as err:
                raise d.error(f"options must be plain YAML values: {err}", where) from err
            out.append(dict(item))
        canon = [_canonical(o) for o in out]
        if len(set(canon)) != len(canon):
            raise d.error("two option mappings are the same (they would be the same jobs)",
                          ("options",))
        return out

    def check_with_models(self, models: list[Path], options: list[dict[str, Any]]) -> None:
        """Every override mapping against every model's own ``synthesis:`` block (basis
        needs template: custom, dsos needs level_set, trace memory, ...), before any job
        runs.  A model whose own file is broken is left to its jobs, which report it."""
        from ..options import InFile, validate_options
        for model in models:
            base = _model_options(model)
            if base is None:
                continue
            opts, n_states = base
            for i, item in enumerate(options):
                note = f" (with the synthesis: options of model {_display(model)})"
                validate_options(item, source=InFile(self.doc, ("options", i), note),
                                 base=opts, n_states=n_states)

    def timeout(self) -> float | None:
        raw = self.data.get("timeout")
        if raw is None:
            return None
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not raw > 0:
            raise self.doc.error(f"timeout must be a positive number of seconds, got {raw!r}",
                                 ("timeout",))
        return float(raw)


def load_batch(path: str | Path) -> Batch:
    """Read and validate a batch file; raises :class:`ModelFileError` naming file, key, line.

    Jobs are ordered model by model, then option mapping, then seed.
    """
    ld = _BatchLoader(path)
    models, seeds, options, timeout = ld.models(), ld.seeds(), ld.options(), ld.timeout()
    ld.check_with_models(models, options)
    jobs: list[Job] = []
    seen: set[str] = set()            # two model paths with the same bytes are one job
    for model in models:
        try:
            fp = model_fingerprint(model)
        except OSError as err:
            raise ModelFileError(f"cannot read model file: {err}", file=str(model)) from err
        for opts in options:
            for seed in seeds:
                jid = job_id(fp, opts, seed)
                if jid not in seen:
                    seen.add(jid)
                    jobs.append(Job(jid, str(model), _display(model), seed, opts))
    data = ld.data
    return Batch(path=str(path), name=str(data.get("name", Path(path).stem)),
                 description=str(data.get("description", "")),
                 models=tuple(str(m) for m in models), seeds=tuple(seeds),
                 options=tuple(options), timeout=timeout, jobs=tuple(jobs))
