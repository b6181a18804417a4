"""Size and wording rules over every module below ``sampler/`` and ``render/``.

- **Module size**: at most ``MAX_MODULE_LINES`` lines, unless ``LONG_MODULES`` names the module
  with its reason.
- **Function size**: at most ``MAX_FUNCTION_LINES`` lines from ``def`` to the last line of the
  body (decorators not counted, docstring counted).
- **Parameters**: a numba kernel (a decorator whose text contains ``jit``) takes at most
  ``MAX_PARAMETERS`` parameters of any kind; any other function at most ``MAX_PARAMETERS``
  positional ones (``self``/``cls`` not counted): keyword-only options of a public API do not
  count.
- **Repeated blocks**: no ``WINDOW`` consecutive normalized lines appear twice anywhere across
  the roots. Normalized: stripped; blank lines, comment-only lines, docstrings and import
  statements dropped (a shared import header is not a repeated block of logic). Overlapping
  windows of one longer repeat are reported once, at its first window.
- **No measurements in comments or docstrings** (``tokenize`` comments, ``ast`` docstrings):
  ``TIMING`` matches a number with a time unit (``0.2 s``, ``12 ms``, ``3 us``, ``40 ns``;
  ``s`` only as a word of its own, so ``8 spp`` and ``2 sets`` pass), a factor or percentage
  that is faster or slower (``3x faster``, ``2.5 x slower``, ``20% less time``), ``before``
  or ``after`` within a few characters of a number with a unit (``0.21 s before``,
  ``after: 3 ms``), a factor's speed-up (``2.5x speedup``) and the word ``measured``.
  ``2 x 2 pixels``, ``64 spp``, ``2**16 bins``, ``the first 8 levels after the pilot`` and
  ``speedup`` as the name of a computed quantity pass.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import io
import re
import tokenize
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROOTS = ["sampler", "render"]
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80
MAX_PARAMETERS = 10
WINDOW = 6
#: Modules allowed over MAX_MODULE_LINES: path -> why.
LONG_MODULES: dict[str, str] = {}

_NUMBER = r"\d+(?:\.\d+)?"
_UNIT = r"(?:ms|s|µs|us|ns|%|x|MB|KB|GB)"
TIMING = re.compile(
    rf"\b{_NUMBER}\s*(?:ms|µs|us|ns)\b"
    rf"|\b{_NUMBER}\s*s\b(?![-'])"
    rf"|\b{_NUMBER}\s*(?:x|%)\s*(?:faster|slower|less time|more time|quicker)\b"
    rf"|\b{_NUMBER}\s*{_UNIT}\s*,?\s*(?:before|after)\b"
    rf"|\b(?:before|after)\s*[:=(]?\s*{_NUMBER}\s*{_UNIT}(?!\w)"
    rf"|\b{_NUMBER}\s*x\s+(?:the\s+)?speed-?up\b"
    r"|\bmeasured\b",
    re.IGNORECASE)


def modules() -> list[Path]:
    return sorted(path for root in ROOTS for path in (ROOT / root).rglob("*.py"))


def name(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


MODULES = modules()


def functions(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def is_kernel(node) -> bool:
    return any("jit" in ast.unparse(decorator) for decorator in node.decorator_list)


def parameter_count(node) -> int:
    args = node.args
    if is_kernel(node):
        return (len(args.posonlyargs) + len(args.args) + len(args.kwonlyargs)
                + (args.vararg is not None) + (args.kwarg is not None))
    positional = [a.arg for a in args.posonlyargs + args.args]
    if positional[:1] in (["self"], ["cls"]):
        positional = positional[1:]
    return len(positional)


def docstring_nodes(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                yield body[0]


def texts(path: Path):
    """(line, text) of every comment and docstring of ``path``."""
    source = path.read_text()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            yield token.start[0], token.string
    for node in docstring_nodes(ast.parse(source)):
        for offset, line in enumerate(node.value.value.splitlines()):
            yield node.lineno + offset, line


def normalized_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, stripped text) of the lines that count for repeats."""
    source = path.read_text()
    tree = ast.parse(source)
    skipped = set()
    for node in docstring_nodes(tree):
        skipped.update(range(node.lineno, node.end_lineno + 1))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            skipped.update(range(node.lineno, node.end_lineno + 1))
    out = []
    for number, line in enumerate(source.splitlines(), 1):
        text = line.strip()
        if text and not text.startswith("#") and number not in skipped:
            out.append((number, text))
    return out


@functools.cache
def repeated_blocks() -> dict[str, list[str]]:
    """Per module, the ``file:line`` places of every block of WINDOW normalized lines found
    more than once that starts in it (a repeat is listed under each file it is in)."""
    lines = {name(path): normalized_lines(path) for path in MODULES}
    places = defaultdict(list)
    keys = {}
    for file, rows in lines.items():
        for i in range(len(rows) - WINDOW + 1):
            text = "\n".join(row[1] for row in rows[i:i + WINDOW])
            key = hashlib.sha1(text.encode()).hexdigest()
            places[key].append((file, i))
            keys[file, i] = key
    found = defaultdict(list)
    for key, where in places.items():
        if len(where) < 2:
            continue
        previous = [(file, i - 1) for file, i in where]
        if (all(p in keys for p in previous) and len({keys[p] for p in previous}) == 1
                and len(places[keys[previous[0]]]) == len(where)):
            continue  # the continuation of a repeat listed at its first window
        text = ", ".join(f"{file}:{lines[file][i][0]}" for file, i in where)
        for file in dict.fromkeys(file for file, _ in where):
            found[file].append(text)
    return found


@pytest.mark.parametrize("path", MODULES, ids=name)
def test_module_size(path):
    count = len(path.read_text().splitlines())
    limit = MAX_MODULE_LINES if name(path) not in LONG_MODULES else float("inf")
    assert count <= limit, f"{name(path)} has {count} lines (at most {MAX_MODULE_LINES})"


@pytest.mark.parametrize("path", MODULES, ids=name)
def test_function_size(path):
    long = [f"{name(path)}:{node.lineno} {node.name} has {node.end_lineno - node.lineno + 1} lines"
            for node in functions(ast.parse(path.read_text()))
            if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


@pytest.mark.parametrize("path", MODULES, ids=name)
def test_parameter_count(path):
    many = [f"{name(path)}:{node.lineno} {node.name} takes {parameter_count(node)}"
            f"{' (numba kernel)' if is_kernel(node) else ' positional'}"
            for node in functions(ast.parse(path.read_text()))
            if parameter_count(node) > MAX_PARAMETERS]
    assert not many, f"over {MAX_PARAMETERS} parameters:\n" + "\n".join(many)


@pytest.mark.parametrize("path", MODULES, ids=name)
def test_no_repeated_blocks(path):
    found = repeated_blocks().get(name(path), [])
    assert not found, (f"blocks of {WINDOW} lines repeated (factor them out):\n"
                       + "\n".join(found))


@pytest.mark.parametrize("path", MODULES, ids=name)
def test_no_measurements_in_comments_or_docstrings(path):
    hits = [f"{name(path)}:{line}: {text.strip()}" for line, text in texts(path)
            if TIMING.search(text)]
    assert not hits, "measurements belong in docs/, not in code:\n" + "\n".join(hits)


def test_long_modules_are_real_exceptions():
    """An exception for a module that is gone or back under the limit is stale."""
    stale = [path for path in LONG_MODULES
             if not (ROOT / path).exists()
             or len((ROOT / path).read_text().splitlines()) <= MAX_MODULE_LINES]
    assert not stale, f"stale LONG_MODULES entries: {stale}"


@pytest.mark.parametrize("text", [
    "0.21 s before, 0.17 s after", "takes 12 ms", "3 us a call", "40 ns per pair", "0.5 s.",
    "3x faster", "2.5 x slower", "20% less time", "after: 3 ms", "2.5x speedup",
    "measured on a quiet machine"])
def test_timing_pattern_catches(text):
    assert TIMING.search(text)


@pytest.mark.parametrize("text", [
    "2 x 2 pixels", "64 spp", "2**16 bins", "the first 8 levels after the pilot", "4 sets",
    "the equal-error speedup", "the 2x experiment", "1 / 1.05 from a tie", "at most 2 s-curves",
    "before the first 8 samples"])
def test_timing_pattern_passes(text):
    assert not TIMING.search(text)
