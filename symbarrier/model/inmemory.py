"""Models given as Python data: the plain document a mapping stands for, and its hash.

``load_model({...})`` reads a mapping in the model-file schema.  Before the loader's checks
(the same ones a file gets) the mapping is turned into what ``yaml.safe_load`` would have
produced, so every check and message applies unchanged:

* mappings (keys must be strings) -> ``dict``; lists and tuples -> ``list``;
* numpy arrays -> nested lists: numeric arrays as float64 values (``float32`` weights become
  the doubles they stand for, exactly), string arrays as strings;
* numpy scalars -> ``int``/``float``/``bool``/``str``; ``os.PathLike`` -> its path string;
* anything else (a CasADi expression, a set, an object) is refused at its key path.

Cycles (a mapping inside itself) and nesting deeper than :data:`~.yamlio.MAX_DEPTH` levels
are refused, as in a YAML file, and so are shared containers whose expansion revisits more
than :data:`~.yamlio.MAX_ALIAS_NODES` of them (the in-memory alias bomb).

:func:`canonical_sha256` is the hash a certificate of such a model records as
``model_sha256``: the SHA-256 of the UTF-8 of ``json.dumps(plain, sort_keys=True,
separators=(",", ":"), ensure_ascii=False)``, floats written as ``repr`` (shortest
round-trip) and arrays as lists of float64 values.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ModelFileError
from .yamlio import MAX_ALIAS_NODES, MAX_DEPTH, KeyPath

__all__ = ["plain_document", "canonical_sha256"]

_PLAIN = "plain data (mappings, lists, strings, numbers, booleans, None or numpy arrays)"


def _fail(source: str, path: KeyPath, message: str) -> ModelFileError:
    return ModelFileError(message, file=source, key=".".join(str(p) for p in path) or None)


def _array(value: np.ndarray, source: str, path: KeyPath) -> Any:
    if value.dtype.kind in "iuf":
        return value.astype(np.float64).tolist()
    if value.dtype.kind in "bUS":
        return value.tolist()
    raise _fail(source, path, f"expected {_PLAIN}, got a numpy array of dtype {value.dtype}")


def _scalar(value: Any, source: str, path: KeyPath) -> Any:
    """A leaf as YAML would give it, or a :class:`ModelFileError` at ``path``."""
    if value is None or type(value) in (str, bool, int, float):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, str):
        return str(value)
    if isinstance(value, np.ndarray):
        return _array(value, source, path)
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise _fail(source, path, f"expected {_PLAIN}, got {type(value).__name__}")


def plain_document(data: Mapping[str, Any], source: str) -> dict[str, Any]:
    """The plain copy of ``data`` (see the module docstring); errors name ``source``."""
    if not isinstance(data, Mapping):
        raise _fail(source, (), f"a model given in Python is a mapping in the model-file "
                    f"schema, got {type(data).__name__}")
    root: dict = {}
    stack: list[tuple[Any, KeyPath, Any, Any, frozenset]] = [(data, (), None, None, frozenset())]
    seen: set[int] = set()
    revisits = 0
    while stack:
        value, path, parent, slot, on_path = stack.pop()
        if isinstance(value, (Mapping, list, tuple)):
            if id(value) in on_path:
                raise _fail(source, path, "a mapping or list contains itself")
            if len(path) > MAX_DEPTH:
                raise _fail(source, path, f"the data is nested more than {MAX_DEPTH} levels deep")
            if id(value) in seen:
                revisits += 1
                if revisits > MAX_ALIAS_NODES:
                    raise _fail(source, path, f"shared lists and mappings repeat more than "
                                f"{MAX_ALIAS_NODES} times; build the document without them")
            seen.add(id(value))
            inner = on_path | {id(value)}
            if isinstance(value, Mapping):
                out: Any = root if parent is None else {}
                for key in value:       # the keys in their order; the values filled below
                    if not isinstance(key, str):
                        raise _fail(source, (*path, key), f"mapping keys must be strings, got "
                                    f"{type(key).__name__} {key!r}")
                    out[key] = None
                stack.extend((item, (*path, key), out, key, inner)
                             for key, item in reversed(list(value.items())))
            else:
                out = [None] * len(value)
                stack.extend((item, (*path, i), out, i, inner)
                             for i, item in reversed(list(enumerate(value))))
        else:
            out = _scalar(value, source, path)
        if parent is not None:
            parent[slot] = out
    return root


def canonical_sha256(plain: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of a plain document (see the module docstring)."""
    text = json.dumps(plain, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
