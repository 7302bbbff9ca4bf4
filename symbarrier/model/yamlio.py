"""YAML reading that remembers where each key is, so errors can name the line."""

from __future__ import annotations

import json
import keyword
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from ..errors import ModelFileError, did_you_mean
from ..fileio import MAX_TEXT_BYTES, read_text_file
from .names import describe, lookalike_hint, normalize

KeyPath = tuple[Any, ...]
#: libyaml's C loader when PyYAML was built with it (10-20x faster on large network files)
SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


#: bounds on a YAML document's node graph (aliases are expanded in the walk)
MAX_DEPTH = 200
MAX_ALIAS_NODES = 100_000


def _walk(doc: YamlDoc, root: yaml.Node, lines: dict[KeyPath, int]) -> None:
    """Record the line of every key path, iteratively.

    Refuses what Python code could not traverse in bounded time: a recursive alias (a node
    inside itself), nesting deeper than :data:`MAX_DEPTH`, aliases whose expansion visits more
    than :data:`MAX_ALIAS_NODES` nodes a second time (an alias bomb), and duplicate keys
    (YAML forbids them; PyYAML would keep the last one silently).
    """
    stack: list[tuple[yaml.Node, KeyPath, bool]] = [(root, (), False)]
    on_path: set[int] = set()
    seen: set[int] = set()
    revisits = 0
    while stack:
        node, path, leaving = stack.pop()
        if leaving:
            on_path.discard(id(node))
            continue
        if id(node) in on_path:
            raise doc.error("recursive YAML alias: a node contains itself", path)
        if id(node) in seen:
            revisits += 1
            if revisits > MAX_ALIAS_NODES:
                raise doc.error(f"YAML aliases expand to more than {MAX_ALIAS_NODES} repeated "
                                "nodes (an alias bomb?); write the values out", path)
        seen.add(id(node))
        if len(path) > MAX_DEPTH:
            raise doc.error(f"the YAML is nested more than {MAX_DEPTH} levels deep", path)
        lines.setdefault(path, node.start_mark.line + 1)
        if node.tag not in PLAIN_TAGS:
            raise doc.error(f"YAML tag '{node.tag}' is not allowed: values are plain "
                            "numbers, strings, booleans, null, lists and mappings (quote a "
                            "date or a tagged value to make it a string)", path)
        if isinstance(node, yaml.MappingNode):
            on_path.add(id(node))
            stack.append((node, path, True))
            keys: dict[tuple[str, Any], int] = {}
            children = []
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise doc.error("a mapping key must be a plain name or number, not a "
                                    "list or a mapping", path)
                ident = (key_node.tag, key_node.value if isinstance(key_node, yaml.ScalarNode)
                         else id(key_node))
                line = key_node.start_mark.line + 1
                if ident in keys and key_node.tag != "tag:yaml.org,2002:merge":
                    raise doc.error(f"duplicate key '{key_node.value}' (lines {keys[ident]} "
                                    f"and {line}); a key may appear once per mapping",
                                    (*path, key_node.value))
                keys[ident] = line
                sub = (*path, key_node.value)
                lines[sub] = line
                children.append((value_node, sub, False))
            stack.extend(reversed(children))
        elif isinstance(node, yaml.SequenceNode):
            on_path.add(id(node))
            stack.append((node, path, True))
            stack.extend(reversed([(item, (*path, i), False)
                                   for i, item in enumerate(node.value)]))


#: the only node tags a symbarrier file may use (implicit or explicit): YAML's JSON-like core
PLAIN_TAGS = frozenset(f"tag:yaml.org,2002:{t}" for t in
                       ("str", "int", "float", "bool", "null", "seq", "map", "merge"))


def _not_keyword(doc: YamlDoc, name: str, path: KeyPath) -> None:
    """Expressions are a subset of Python's, so a Python keyword cannot be a name."""
    if keyword.iskeyword(normalize(name)):
        raise doc.error(f"'{name}' is a Python keyword and cannot be used as a name in "
                        "expressions; choose another name", path)


def no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict:
    """``object_pairs_hook`` for JSON: duplicate keys are an error, not "last one wins"."""
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key '{key}'")
        out[key] = value
    return out


class YamlDoc:
    """A parsed YAML (or JSON) file plus the line of every key path.

    Parameters
    ----------
    path : str or Path
        The file to read; ``.json`` files are read as JSON (lines unknown).
    what : str
        What the file is, for messages ("model file", "network file", ...).
    """

    #: key path of this document inside the one it is part of (see :meth:`sub`)
    prefix: KeyPath = ()

    def __init__(self, path: str | Path, what: str = "file", max_bytes: int = MAX_TEXT_BYTES,
                 hint: str = "") -> None:
        self.path = Path(path)
        self.file = str(path)
        self.what = what
        self.lines: dict[KeyPath, int] = {}
        self.text = read_text_file(path, what, max_bytes, hint)
        json_file = self.path.suffix.lower() == ".json"
        try:
            if json_file:
                self.data = json.loads(self.text, object_pairs_hook=no_duplicate_keys)
            else:
                root = yaml.compose(self.text, Loader=SafeLoader)
                if root is None:
                    self.data = None
                else:
                    _walk(self, root, self.lines)
                    try:
                        self.data = yaml.SafeLoader(self.text).construct_document(root)
                    except (AttributeError, TypeError) as err:
                        # PyYAML's constructors crash on some tagged scalars whose text
                        # does not fit the tag (e.g. '!!timestamp x')
                        raise ValueError(f"a tagged value does not fit its tag ({err})") \
                            from err
        except (yaml.YAMLError, json.JSONDecodeError) as err:
            line = getattr(getattr(err, "problem_mark", None), "line", None)
            line = line + 1 if line is not None else getattr(err, "lineno", None)
            raise ModelFileError(f"malformed {'JSON' if json_file else 'YAML'}"
                                 f": {str(err).splitlines()[0]}", file=self.file,
                                 line=line) from err
        except ModelFileError:
            raise
        except RecursionError as err:
            raise ModelFileError(f"malformed {'JSON' if json_file else 'YAML'}: nested too "
                                 "deeply", file=self.file) from err
        except (ValueError, OverflowError, MemoryError) as err:
            # e.g. an integer of more than 4300 digits, or a duplicate JSON key
            text = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise ModelFileError(f"cannot read a value in the {what}: {text}",
                                 file=self.file) from err

    @classmethod
    def from_data(cls, data: Any, file: str, what: str = "file",
                  lines: dict[KeyPath, int] | None = None, prefix: KeyPath = ()) -> YamlDoc:
        """A document already in memory (a Python mapping, or a part of another document).

        ``file`` names it in messages (``<dict>``, a caller's ``source=``); ``text`` is None.
        Key paths are as for a file; lines are known only from ``lines`` (a parent YAML
        file's), so messages about a Python mapping have none.
        """
        doc = cls.__new__(cls)
        doc.path, doc.file, doc.what, doc.text = Path(file), file, what, None
        doc.lines, doc.data, doc.prefix = {} if lines is None else lines, data, tuple(prefix)
        return doc

    def sub(self, value: Any, path: KeyPath, what: str) -> YamlDoc:
        """The part ``value`` at ``path`` as a document of its own (a network given inline):
        its errors name this file, the full key path and its line."""
        return YamlDoc.from_data(value, self.file, what, self.lines, (*self.prefix, *path))

    def error(self, message: str, path: KeyPath = ()) -> ModelFileError:
        """A :class:`ModelFileError` located at ``path`` in this file."""
        path = (*self.prefix, *path)
        key = ".".join(str(p) for p in path) or None
        if key and len(path) > 12:    # a deeply nested path: its ends say enough
            key = ".".join(str(p) for p in path[:6]) + ".(...)." + \
                ".".join(str(p) for p in path[-4:])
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
        allowed = [str(a) for a in allowed]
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

    def name_keys(self, value: Any, path: KeyPath, allowed: Iterable[str] | None = None,
                  required: Iterable[str] = ()) -> dict[str, Any]:
        """A mapping whose keys are names, with the keys NFKC-normalised (as the parser reads
        names).  Keys must be identifiers, distinct after normalisation, and (when ``allowed``
        is given) among the ``allowed`` (already normalised) names."""
        if not isinstance(value, Mapping):
            raise self.error(f"expected a mapping name: value, got {type(value).__name__}", path)
        out: dict[str, Any] = {}
        original: dict[str, str] = {}
        for key, item in value.items():
            if not isinstance(key, str) or not key.isidentifier():
                raise self.error(f"'{key}' is not a valid name (letters, digits, _)",
                                 (*path, key))
            _not_keyword(self, key, (*path, key))
            norm = normalize(key)
            if norm in out:
                raise self.error(self._collision(original[norm], key), (*path, key))
            if allowed is not None and norm not in allowed:
                names = list(allowed)
                raise self.error(f"unknown name {describe(key)}{did_you_mean(norm, names)}"
                                 f"{lookalike_hint(key, names)}; declared: {', '.join(names)}",
                                 (*path, key))
            out[norm], original[norm] = item, key
            full = (*self.prefix, *path)
            if norm != key and (*full, key) in self.lines:
                self.lines.setdefault((*full, norm), self.lines[(*full, key)])
        for key in required:
            if key not in out:
                raise self.error(f"missing required key '{key}'", path)
        return out

    @staticmethod
    def _collision(first: str, second: str) -> str:
        return (f"{describe(first)} and {describe(second)} are the same name after Unicode "
                f"NFKC normalisation ('{normalize(second)}'), which is how names in "
                "expressions are read; rename one of them")

    def name_list(self, value: Any, path: KeyPath) -> tuple[str, ...]:
        """A list of distinct identifier strings, NFKC-normalised (see :mod:`.names`)."""
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error("expected a list of names, e.g. [x1, x2]", path)
        seen: dict[str, str] = {}
        for i, name in enumerate(value):
            if not name.isidentifier():
                raise self.error(f"'{name}' is not a valid name (letters, digits, _)", (*path, i))
            _not_keyword(self, name, (*path, i))
            norm = normalize(name)
            if norm in seen:
                raise self.error(f"names must be distinct: {self._collision(seen[norm], name)}"
                                 if seen[norm] != name else
                                 f"names must be distinct: '{name}' is listed twice", (*path, i))
            seen[norm] = name
        return tuple(seen)

    def version(self, key: str, supported: int) -> None:
        """Check the format-version key, e.g. ``symbarrier: 1`` (an integer, not ``true``)."""
        if not isinstance(self.data, Mapping):
            raise self.error(f"a {self.what} must be a YAML mapping starting with "
                             f"'{key}: {supported}'")
        if key not in self.data:
            raise self.error(f"missing format version: add '{key}: {supported}' at the top")
        value = self.data[key]
        if type(value) is not int or value != supported:
            raise self.error(f"unsupported format version {value!r}"
                             f"{'' if type(value) is int else f' ({type(value).__name__})'}; "
                             f"this symbarrier reads version {supported} (the integer "
                             f"'{key}: {supported}')", (key,))
