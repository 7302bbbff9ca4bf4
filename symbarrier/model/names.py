"""Names as the parser sees them: NFKC normalisation and look-alike detection.

Python's parser NFKC-normalises identifiers (``ｋ`` is ``k``, ``µ`` U+00B5 is ``μ`` U+03BC), and
so does the expression grammar, so every *declared* name is normalised the same way before it
is compared.  Two declared names that are equal after normalisation are one name declared
twice.  Characters that NFKC keeps apart but that look alike (Cyrillic ``а`` and Latin ``a``)
get a hint in messages and a warning when both are declared.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Iterable

#: non-ASCII letters that render like an ASCII letter in common fonts (after NFKC); a small
#: hand-made subset of Unicode's confusables.txt covering Cyrillic, Greek and Latin extras
_LOOKALIKE = dict(zip(
    "аеорсухіјѕԁԛԝһӏ" "АВЕКМНОРСТХУІЈЅԚԜ" "αονρικτυχ" "ΑΒΕΖΗΙΚΜΝΟΡΤΥΧ" "ıɑɡ",
    "aeopcyxijsdqwhl" "ABEKMHOPCTXYIJSQW" "aovpiktux" "ABEZHIKMNOPTYX" "iag"))


def normalize(name: str) -> str:
    """The identifier as Python's parser reads it: ``unicodedata.normalize("NFKC", name)``."""
    return unicodedata.normalize("NFKC", name)


def skeleton(name: str) -> str:
    """``name`` normalised, with look-alike letters replaced by the ASCII letter they mimic."""
    return "".join(_LOOKALIKE.get(ch, ch) for ch in normalize(name))


def describe(name: str) -> str:
    """``'а' (U+0430 CYRILLIC SMALL LETTER A)``: the non-ASCII characters of a name spelled out."""
    odd = [ch for ch in dict.fromkeys(name) if ord(ch) > 127]
    if not odd:
        return f"'{name}'"
    chars = ", ".join(f"U+{ord(ch):04X} {unicodedata.name(ch, '?')}" for ch in odd)
    return f"'{name}' ({chars})"


def lookalike_hint(given: str, declared: Iterable[str]) -> str:
    """A hint when ``given`` (not declared) looks like a declared name, else ``""``."""
    norm = normalize(given)
    hint = f" (read as '{norm}' after Unicode NFKC normalisation)" if norm != given else ""
    for name in declared:
        if name != norm and skeleton(name) == skeleton(norm):
            return (f"{hint}; it looks like the declared name {describe(name)} but is a "
                    "different name (other characters)")
    return hint


def lookalike_pairs(names: Iterable[str]) -> list[tuple[str, str]]:
    """Pairs of distinct (normalised) names that look alike."""
    by_skeleton: dict[str, str] = {}
    pairs = []
    for name in names:
        key = skeleton(name)
        if key in by_skeleton and by_skeleton[key] != name:
            pairs.append((by_skeleton[key], name))
        by_skeleton.setdefault(key, name)
    return pairs
