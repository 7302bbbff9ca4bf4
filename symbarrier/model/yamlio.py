"""YAML reading that remembers where each key is, so errors can name the line."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from ..errors import ModelFileError, did_you_mean

KeyPath = tuple[Any, ...]
#: libyaml's C loader when PyYAML was built with it (10-20x faster on large network files)
SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _walk(node: yaml.Node, path: KeyPath, lines: dict[KeyPath, int]) -> None:
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            sub = (*path, key_node.value)
            lines[sub] = key_node.start_mark.line + 1
            _walk(value_node, sub, lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, (*path, i), lines)


class YamlDoc:
    """A parsed YAML (or JSON) file plus the line of every key path.

    Parameters
    ----------
    path : str or Path
        The file to read; ``.json`` files are read as JSON (lines unknown).
    what : str
        What the file is, for messages ("model file", "network file", ...).
    """

    def __init__(self, path: str | Path, what: str = "file") -> None:
        self.path = Path(path)
        self.file = str(path)
        self.what = what
        self.lines: dict[KeyPath, int] = {}
        try:
            self.text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError as err:
            raise ModelFileError(f"{what} not found; check the path", file=self.file) from err
        except (OSError, UnicodeDecodeError) as err:
            raise ModelFileError(f"cannot read {what}: {err}", file=self.file) from err
        try:
            if self.path.suffix.lower() == ".json":
                self.data = json.loads(self.text)
            else:
                root = yaml.compose(self.text, Loader=SafeLoader)
                if root is None:
                    self.data = None
                else:
                    self.data = yaml.SafeLoader(self.text).construct_document(root)
                    _walk(root, (), self.lines)
        except (yaml.YAMLError, json.JSONDecodeError) as err:
            line = getattr(getattr(err, "problem_mark", None), "line", None)
            line = line + 1 if line is not None else getattr(err, "lineno", None)
            raise ModelFileError(f"malformed {'JSON' if self.path.suffix == '.json' else 'YAML'}"
                                 f": {str(err).splitlines()[0]}", file=self.file,
                                 line=line) from err

    def error(self, message: str, path: KeyPath = ()) -> ModelFileError:
        """A :class:`ModelFileError` located at ``path`` in this file."""
        key = ".".join(str(p) for p in path) or None
        line = None
        for i in range(len(path), -1, -1):
            if path[:i] in self.lines:
                line = self.lines[path[:i]]
                break
        return ModelFileError(message, file=self.file, key=key, line=line)

    def where(self, path: KeyPath) -> dict:
        """Keyword arguments (file, key, line) for expression errors at ``path``."""
        err = self.error("", path)
        return {"file": err.file, "key": err.key, "line": err.line}

    def mapping(self, value: Any, path: KeyPath, allowed: Iterable[str],
                required: Iterable[str] = ()) -> Mapping[str, Any]:
        """Check that ``value`` is a mapping with only ``allowed`` keys and all ``required``."""
        allowed = list(allowed)
        if not isinstance(value, Mapping):
            raise self.error(f"expected a mapping with keys {', '.join(allowed)}, "
                             f"got {type(value).__name__}", path)
        for key in value:
            if key not in allowed:
                raise self.error(f"unknown key '{key}'{did_you_mean(str(key), allowed)}; "
                                 f"allowed keys: {', '.join(allowed)}", (*path, key))
        for key in required:
            if key not in value:
                raise self.error(f"missing required key '{key}'", path)
        return value

    def name_list(self, value: Any, path: KeyPath) -> tuple[str, ...]:
        """A list of distinct identifier strings."""
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error("expected a list of names, e.g. [x1, x2]", path)
        for i, name in enumerate(value):
            if not name.isidentifier():
                raise self.error(f"'{name}' is not a valid name (letters, digits, _)", (*path, i))
        if len(set(value)) != len(value):
            raise self.error("names must be distinct", path)
        return tuple(value)

    def version(self, key: str, supported: int) -> None:
        """Check the format-version key, e.g. ``symbarrier: 1``."""
        if not isinstance(self.data, Mapping):
            raise self.error(f"a {self.what} must be a YAML mapping starting with "
                             f"'{key}: {supported}'")
        if key not in self.data:
            raise self.error(f"missing format version: add '{key}: {supported}' at the top")
        if self.data[key] != supported:
            raise self.error(f"unsupported format version {self.data[key]!r}; this symbarrier "
                             f"reads version {supported}", (key,))
