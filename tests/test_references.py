"""References in the code's docstrings and comments and in the docs resolve (nothing points nowhere).

In Python files only the docstrings and comments are read (a string in code may name a
file on purpose missing); Markdown, Snakemake and YAML files are read whole. Paths that
git ignores (generated outputs a text may name) are allowed.

Checked in ``src/``, ``tests/``, ``benchmarks/``, ``workflow/``, ``docs/`` and the README:

- every dotted name ``mpfluids.a.b.c`` imports (a module) or is an attribute of one;
- every repository path (``tests/...``, ``docs/...``, ``src/...``, ``config/...``,
  ``workflow/...``, ``benchmarks/...``, ``resources/...``) exists (``{}``, ``*`` and ``<...>``
  patterns are skipped);
- every section cited as ``docs/method.md, "Heading"`` starts a paragraph or heading there;
- no file cites a document outside the repository (the paper's method notes).
"""

import ast
import functools
import importlib
import importlib.util
import io
import re
import subprocess
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(p for top in ("src", "tests", "benchmarks", "workflow", "docs") for p in (ROOT / top).rglob("*")
                 if p.suffix in (".py", ".md", ".smk", ".yaml") and "__pycache__" not in p.parts
                 and p.name != "test_references.py") + [ROOT / "README.md", ROOT / "Snakefile"]
DOTTED = re.compile(r"\bmpfluids(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
PATH = re.compile(r"(?<![\w/.$-])((?:tests|docs|src|config|workflow|benchmarks|resources)/[A-Za-z0-9_./{}*<>-]*[A-Za-z0-9_}])")
SECTION = re.compile(r'docs/method\.md, "([^"]+)"')


def _module_file_exists(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:
        return False


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            if cut == len(parts) and _module_file_exists(name):
                return True  # a module that runs elsewhere (render.blender_cycles: inside Blender, with bpy)
            continue
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                try:  # a submodule not imported by its package
                    obj = importlib.import_module(f"{obj.__name__}.{attr}")
                    continue
                except (ImportError, AttributeError):
                    return False
            obj = getattr(obj, attr)
        return True
    return False


@functools.lru_cache(maxsize=None)
def _text(path):
    """Docstrings and comments of a Python file; the whole of any other file."""
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix != ".py":
        return text
    tree = ast.parse(text)
    docs = [ast.get_docstring(n, clean=False) or "" for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))]
    comments = [t.string for t in tokenize.generate_tokens(io.StringIO(text).readline) if t.type == tokenize.COMMENT]
    return "\n".join(docs + comments)


def _ignored(ref: str) -> bool:
    return subprocess.run(["git", "check-ignore", "-q", ref], cwd=ROOT).returncode == 0


def test_dotted_names_resolve():
    bad = []
    for path in SOURCES:
        for name in sorted(set(DOTTED.findall(_text(path)))):
            name = name.rstrip(".")
            if name.endswith((".py", ".yaml", ".json", ".md")) or name.startswith("mpfluids.egg"):
                continue
            if not _resolves(name):
                bad.append(f"{path.relative_to(ROOT)}: {name}")
    assert not bad, "\n".join(bad)


def test_repository_paths_exist():
    bad = []
    for path in SOURCES:
        for ref in sorted(set(PATH.findall(_text(path)))):
            if any(c in ref for c in "{}*<>") or ref.endswith("/"):
                continue
            ref = ref.rstrip(".")
            if not (ROOT / ref).exists() and not _ignored(ref):
                bad.append(f"{path.relative_to(ROOT)}: {ref}")
    assert not bad, "\n".join(bad)


def test_cited_sections_of_the_method_page_exist():
    page = _text(ROOT / "docs" / "method.md")
    starts = set(re.findall(r"^\*\*(.+?)\*\*", page, flags=re.M)) | set(re.findall(r"^#+ (.+)$", page, flags=re.M))
    bad = []
    for path in SOURCES:
        for title in SECTION.findall(_text(path)):
            if not any(s.startswith(title) for s in starts):
                bad.append(f"{path.relative_to(ROOT)}: {title!r}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("outside", ["METHOD-NOTES", "/".join(["..", "shared"])])  # spelt so: not a citation
def test_nothing_cites_documents_outside_the_repository(outside):
    bad = [str(p.relative_to(ROOT)) for p in SOURCES if outside in _text(p)]
    assert not bad, bad
