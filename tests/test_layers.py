"""The layering of the packages: hardpack ← relax ← compare (README, Layout).

hardpack (the packing file, LS) imports neither relax nor compare; relax imports no compare.
The ``coordinon`` command reaches the later stages only through its entry-point plug-ins
(``[project.entry-points."coordinon.commands"]``), never by importing them.  Read from the
source with :mod:`ast`, so every import counts: module level, inside functions, under
``try``/``if``, and ``importlib.import_module("...")`` / ``__import__("...")`` with a literal name.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: package -> the packages it must not import (the layers above it).
LATER = {"hardpack": ("relax", "compare"), "relax": ("compare",), "compare": ()}


def imported_modules(tree: ast.AST, module: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``tree``; ``module`` resolves relative ones."""
    out = []
    package = module.split(".")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.append((node.lineno, name))
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            f = node.func
            called = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if called in ("import_module", "__import__"):
                out.append((node.lineno, node.args[0].value))
    return out


def sources(package: str):
    """(path, dotted name) of every module; ``pkg.sub.__init__`` for a package, so that relative
    imports resolve against its parent as for any module in it."""
    for path in sorted((ROOT / package).rglob("*.py")):
        yield path, ".".join(path.relative_to(ROOT).with_suffix("").parts)


@pytest.mark.parametrize("package", sorted(LATER))
def test_no_import_of_a_later_layer(package):
    found = list(sources(package))
    assert found, f"no sources under {ROOT / package}"
    bad = []
    for path, module in found:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for line, name in imported_modules(tree, module):
            if name.split(".")[0] in LATER[package]:
                bad.append(f"{path.relative_to(ROOT)}:{line}: imports {name}")
    assert not bad, f"{package} must not import {LATER[package]}:\n" + "\n".join(bad)


def test_the_check_sees_every_kind_of_import():
    """The scanner itself: function-level, relative, conditional and importlib imports are all found."""
    text = """
import relax.scene
from compare import analyze
def f():
    from relax.driver import run
    import importlib
    importlib.import_module("compare.report")
    __import__("relax")
try:
    from ..compare import x
except ImportError:
    pass
from . import box
"""
    names = {name for _, name in imported_modules(ast.parse(text), "hardpack.sub.mod")}
    assert {
        "relax.scene",
        "compare",
        "relax.driver",
        "compare.report",
        "relax",
        "hardpack.compare",
        "hardpack.sub",
    } <= names
