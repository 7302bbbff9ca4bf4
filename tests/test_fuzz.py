"""Fuzzing the model and network readers: no mutation of a shipped file may crash or hang.

A seeded RNG makes :data:`N_CASES` mutations of the shipped models (``models/**/*.yaml``) and
of their network files, in these classes (see :data:`MUTATIONS`): deleted, renamed,
duplicated and swapped keys; values replaced by wrong types (strings, lists, mappings,
booleans, null, huge/tiny/NaN/inf numbers, integers above 1.8e308); truncated files; random
bytes and random Unicode inserted; deleted/duplicated lines; YAML aliases, recursive aliases,
alias bombs and tags; deep nesting; long, deeply nested, broken and non-finite expressions;
look-alike names.

All cases run in one child process under a memory limit (``RLIMIT_AS``) with an alarm per
case.  Each case runs ``check-model`` (load, closed loop, template).  The only outcomes allowed
are success and a :class:`~symbarrier.errors.SymbarrierError` (exit 2); any other exception, a
timeout or a dead child fails the test with the case and its traceback.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
N_CASES = 400
SEED = 20261215
CASE_SECONDS = 20
MEMORY_BYTES = 6 << 30

#: source models: the small ones (large networks only slow the loop down, not cover more code)
SOURCES = sorted(p for p in (ROOT / "models").rglob("*.yaml") if "controllers" not in p.parts
                 and not any(f"tansig_{n}" in p.name for n in (100, 300, 500, 700, 1000)))

WRONG = [
    "abc", "", "x1^", "1/0", "ｘ1", "\u0430", [1, 2], [], {}, {"a": 1}, True, False, None,
    0, -1, 1e308, -1e-320, float("nan"), float("inf"), float("-inf"), 10 ** 400, 2 ** 63,
    "1" * 500, [[[[[[1]]]]]], [None], ["x1", "x1"], {"box": {}}, "sin(" * 50, "-" * 3000 + "1",
    " + ".join(["x1"] * 3000), "__import__('os')", "x1 <= 1", "é", "\x00", "\ufeff",
]


def _load(text: str):
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def _dump(data, **kwargs) -> str:
    return yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), **kwargs)


def _paths(data) -> list[tuple]:
    """Every key path in nested dicts/lists (iterative)."""
    out, stack = [], [((), data)]
    while stack:
        path, node = stack.pop()
        items = node.items() if isinstance(node, dict) else \
            enumerate(node) if isinstance(node, list) else ()
        for k, v in items:
            out.append((*path, k))
            stack.append(((*path, k), v))
    return out


def _get(data, path):
    for p in path:
        data = data[p]
    return data


def _structural(rng: random.Random, text: str, kind: str) -> str:
    data = _load(text)
    paths = _paths(data)
    if not paths:
        return text
    path = rng.choice(paths)
    parent, key = _get(data, path[:-1]), path[-1]
    if kind == "delete_key":
        del parent[key]
    elif kind == "wrong_type":
        parent[key] = rng.choice(WRONG)
    elif kind == "rename_key" and isinstance(parent, dict):
        parent[str(key)[:-1] + rng.choice("xyz_ｋ") if str(key) else "k"] = parent.pop(key)
    elif kind == "swap_values":
        other = rng.choice(paths)
        try:
            a, b = _get(data, path), _get(data, other)
            parent[key], _get(data, other[:-1])[other[-1]] = b, a
        except (KeyError, IndexError, TypeError):
            parent[key] = None
    elif kind == "deep_nesting":
        value = 1
        for _ in range(rng.choice([50, 150, 300])):
            value = [value] if rng.random() < 0.5 else {"k": value}
        parent[key] = value
    else:
        parent[key] = rng.choice(WRONG)
    return _dump(data, sort_keys=False, allow_unicode=True, width=1 << 20)


def _textual(rng: random.Random, text: str, kind: str) -> bytes:
    lines = text.splitlines(keepends=True)
    if kind == "truncate":
        return text.encode()[:rng.randrange(len(text.encode()) + 1)]
    if kind == "random_bytes":
        raw = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            raw.insert(rng.randrange(len(raw) + 1), rng.randrange(256))
        return bytes(raw)
    if kind == "random_unicode":
        pool = "ｘµμа−²\u00a0\u200b\ufeff\U0001d465é✓{}[]&*!|>%@`'\"#:,-?\t\\"
        chars = list(text)
        for _ in range(rng.randint(1, 6)):
            chars.insert(rng.randrange(len(chars) + 1), rng.choice(pool))
        return "".join(chars).encode()
    if kind == "delete_line" and lines:
        del lines[rng.randrange(len(lines))]
    elif kind == "duplicate_line" and lines:
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
    elif kind == "swap_lines" and len(lines) > 1:
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    return "".join(lines).encode()


def _yaml_special(rng: random.Random, text: str, kind: str) -> str:
    data = _load(text)
    keys = [k for k in data if k != "symbarrier" and k != "symbarrier-network"]
    key = rng.choice(keys)
    if kind == "alias":          # reuse one value elsewhere through an anchor
        other = rng.choice(keys)
        dumped = _dump({key: data[key]}, sort_keys=False, allow_unicode=True)
        head = dumped.replace(f"{key}:", f"{key}: &anchor", 1)
        rest = {k: v for k, v in data.items() if k not in (key, other)}
        return head + _dump(rest, sort_keys=False) + f"{other}: *anchor\n"
    if kind == "recursive_alias":
        rest = {k: v for k, v in data.items() if k != key}
        return _dump(rest, sort_keys=False) + f"{key}: &r {{a: 1, b: *r}}\n"
    if kind == "alias_bomb":
        bomb = "bomb0: &b0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
            f"bomb{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9)}]\n" for i in range(1, 9))
        rest = {k: v for k, v in data.items() if k != key}
        return bomb + _dump(rest, sort_keys=False) + f"{key}: *b8\n"
    if kind == "tag":
        tag = rng.choice(["!!python/object:os.system", "!!binary", "!!set", "!!omap",
                          "!!timestamp", "!!float", "!!str", "!custom"])
        return text.replace(f"{key}:", f"{key}: {tag}", 1)
    return text


def _expression(rng: random.Random, text: str, kind: str) -> str:
    data = _load(text)
    dyn = data.get("dynamics")
    if not isinstance(dyn, dict) or not dyn:
        return text
    state = rng.choice(list(dyn))
    states = [str(s) for s in data.get("states", [])] + ["pi"]
    names = states + ["e", "u", "q"]
    if kind == "long_expression":
        n = rng.choice([300, 1000, 3000])
        dyn[state] = " + ".join(f"{rng.uniform(-1, 1)!r}*{rng.choice(states)}" for _ in range(n))
    elif kind == "deep_expression":
        n = rng.choice([200, 900, 1100, 5000])
        fn = rng.choice(["sin(", "(", "-(", "exp(-", "abs("])
        dyn[state] = fn * n + rng.choice(states) + ")" * n
    elif kind == "broken_expression":
        soup = ["(", ")", "+", "-", "*", "/", "^", "**", ",", "<=", "sin", "atan2", "1e999",
                "0x1F", "1_0", ".", "[", "x1", "1/0", "log(0)", " ", "ｋ", "２", "lambda", "if"]
        dyn[state] = "".join(rng.choice(soup + names) for _ in range(rng.randint(1, 12)))
    elif kind == "nonfinite_expression":
        dyn[state] = rng.choice(["1/0", "x1/0", "log(0)", "sqrt(-1)", "10^400", "exp(1e5)",
                                 "0/0", "acos(2)*x1", "1e308*10"])
    return _dump(data, sort_keys=False, allow_unicode=True, width=1 << 20)


def _lookalike(rng: random.Random, text: str, kind: str) -> str:
    """Swap one letter for a fullwidth (NFKC-equal) or Cyrillic/Greek (look-alike) letter."""
    swaps = {"a": "аａ", "e": "еｅ", "o": "оο", "x": "хｘ", "k": "ｋκ", "u": "ｕυ", "p": "рｐ",
             "1": "１", "_": "＿", "V": "Ｖ", "m": "ｍ"}
    spots = [i for i, ch in enumerate(text) if ch in swaps]
    if not spots:
        return text
    for i in rng.sample(spots, min(len(spots), rng.randint(1, 3))):
        text = text[:i] + rng.choice(swaps[text[i]]) + text[i + 1:]
    return text


MUTATIONS = {
    "delete_key": _structural, "wrong_type": _structural, "rename_key": _structural,
    "swap_values": _structural, "deep_nesting": _structural,
    "truncate": _textual, "random_bytes": _textual, "random_unicode": _textual,
    "delete_line": _textual, "duplicate_line": _textual, "swap_lines": _textual,
    "alias": _yaml_special, "recursive_alias": _yaml_special, "alias_bomb": _yaml_special,
    "tag": _yaml_special,
    "long_expression": _expression, "deep_expression": _expression,
    "broken_expression": _expression, "nonfinite_expression": _expression,
    "lookalike": _lookalike,
}


def make_cases(folder: Path, n: int = N_CASES, seed: int = SEED) -> list[dict]:
    """Write ``n`` mutated copies (model + network when it has one) under ``folder``."""
    rng = random.Random(seed)
    cases = []
    for i in range(n):
        source = rng.choice(SOURCES)
        kind = rng.choice(sorted(MUTATIONS))
        case = folder / f"case{i:03d}"
        (case / "controllers").mkdir(parents=True)
        model_text = source.read_text(encoding="utf-8")
        net_ref = _load(model_text).get("controller", {}).get("network")
        target = "model"
        if net_ref:
            net_text = (source.parent / net_ref).read_text(encoding="utf-8")
            if rng.random() < 0.35 and MUTATIONS[kind] is not _expression:
                target, net_text = "network", MUTATIONS[kind](rng, net_text, kind)
            net_path = case / net_ref
            net_path.parent.mkdir(parents=True, exist_ok=True)
            net_path.write_bytes(net_text if isinstance(net_text, bytes) else net_text.encode())
        if target == "model":
            model_text = MUTATIONS[kind](rng, model_text, kind)
        model = case / source.name
        model.write_bytes(model_text if isinstance(model_text, bytes) else model_text.encode())
        cases.append({"id": i, "model": str(model), "source": source.name, "kind": kind,
                      "target": target})
    return cases


def _run_cases(cases_file: str) -> None:
    """Child process: run every case under a memory limit and an alarm; print JSON results."""
    import argparse
    import contextlib
    import io
    import resource
    import signal
    import time
    import traceback

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))
    sys.path.insert(0, str(ROOT))
    from symbarrier.cli import cmd_check_model
    from symbarrier.errors import SymbarrierError

    class CaseTimeout(BaseException):
        pass

    def on_alarm(signum, frame):
        raise CaseTimeout()

    signal.signal(signal.SIGALRM, on_alarm)
    results = []
    for case in json.loads(Path(cases_file).read_text()):
        print(f"case {case['id']}: {case['kind']} of {case['model']}", file=sys.stderr,
              flush=True)
        start = time.perf_counter()
        outcome, detail = "ok", ""
        signal.alarm(CASE_SECONDS)
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                cmd_check_model(argparse.Namespace(model=case["model"]))
        except SymbarrierError as err:
            outcome, detail = "exit2", str(err)[:300]
        except CaseTimeout:
            outcome, detail = "timeout", f"more than {CASE_SECONDS} s"
        except BaseException:  # noqa: BLE001 - anything else is the bug this test looks for
            outcome, detail = "crash", traceback.format_exc()[-3000:]
        finally:
            signal.alarm(0)
        results.append({**case, "outcome": outcome, "detail": detail,
                        "seconds": round(time.perf_counter() - start, 3)})
    print(json.dumps(results))


def test_fuzzed_models_never_crash(tmp_path):
    cases = make_cases(tmp_path)
    cases_file = tmp_path / "cases.json"
    cases_file.write_text(json.dumps(cases))
    proc = subprocess.run([sys.executable, __file__, str(cases_file)], capture_output=True,
                          text=True, timeout=CASE_SECONDS * 4 + 240, cwd=ROOT)
    assert proc.returncode == 0, \
        f"the fuzz child died (rc {proc.returncode}) in the last case: {proc.stderr[-3000:]}"
    results = json.loads(proc.stdout.splitlines()[-1])
    assert len(results) == N_CASES
    bad = [r for r in results if r["outcome"] not in ("ok", "exit2")]
    report = "\n\n".join(f"case {r['id']} ({r['kind']} of {r['target']} {r['source']}, "
                         f"{r['model']}): {r['outcome']}\n{r['detail']}" for r in bad[:5])
    assert not bad, f"{len(bad)} of {N_CASES} fuzz cases crashed or hung:\n{report}"
    kinds = {r["kind"] for r in results}
    assert kinds == set(MUTATIONS), f"classes never drawn: {set(MUTATIONS) - kinds}"
    # the mutations must reach the checks, not all bounce off one early error
    assert sum(r["outcome"] == "exit2" for r in results) >= N_CASES // 2
    assert sum(r["outcome"] == "ok" for r in results) >= 10


if __name__ == "__main__":
    _run_cases(sys.argv[1])
