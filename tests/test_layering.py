"""Dependencies point down: every import inside pc_from_image goes to a lower layer (issue 14).

MAY_IMPORT below is the layer order, as data: each package (or top-level module) of
pc_from_image and the packages it may import. The test reads every module with `ast` and checks
each import, at module level and inside functions alike (a lazy import is still a dependency;
it only moves the cost). A new package fails the test until it is given its place here.
Imports made from strings (importlib, the root package's lazy names) are not seen.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = "pc_from_image"
PACKAGE_DIR = Path(__file__).resolve().parents[1] / PACKAGE

# package -> the packages it may import (its lower layers), bottom to top.
MAY_IMPORT: dict[str, set[str]] = {
    "config": set(),  # model configs and presets: plain data
    "devices": set(),  # the --device choices and their resolution
    "overrides": set(),  # the dotted --set overrides of config dataclasses
    "geometry": set(),  # camera, crop, focal, projection, bounding sphere: the conventions all share
    "encoding": {"geometry"},  # the BPS grid encoding
    "io": {"geometry"},  # file formats: photos, clouds, depth maps, previews
    "metrics": {"geometry"},  # Chamfer, EMD, IoU, F-score and their normalisation
    "losses": {"geometry", "encoding", "metrics"},
    "models": {"config", "geometry", "encoding", "io"},
    "preprocess": {"geometry", "io"},  # photo + mask -> the network's input: reconstruct's and the folder data set's one path
    "data": {"overrides", "geometry", "io", "preprocess"},  # data sets: synthesis, rendering, real-data adapters
    "inference": {"config", "devices", "geometry", "encoding", "io", "preprocess", "models"},  # photo -> cloud
    "training": {"config", "devices", "overrides", "geometry", "encoding", "io", "preprocess", "metrics", "losses", "models", "data", "inference"},
    "evaluation": {"config", "devices", "overrides", "geometry", "encoding", "io", "preprocess", "metrics", "losses", "models", "data", "inference", "training"},
    "cli": {"config", "devices", "overrides", "geometry", "encoding", "io", "preprocess", "metrics", "losses", "models", "data", "inference", "training", "evaluation"},
    "__main__": {"cli"},  # `python -m pc_from_image`: the pcfi entry point
}

# The rules issue 14 names, as (importer, imported) packages the table must never allow.
ISSUE_RULES = [
    ("inference", "training"),
    ("io", "data"),
    ("metrics", "data"),
    ("geometry", "data"),
    ("inference", "data"),  # data.adapters.folder and inference do not import each other: what both need is in io and preprocess
    ("data", "inference"),
    ("preprocess", "inference"),
    ("preprocess", "data"),
    *((name, "cli") for name in MAY_IMPORT if name not in ("cli", "__main__")),  # nothing outside cli imports cli
]

# Imports the table forbids that still exist while other work lands: (importer, imported) module
# prefixes -> why. The main test skips exactly these; test_pending_import_is_gone reports them.
PENDING: dict[tuple[str, str], str] = {}  # none at present


@dataclass(frozen=True)
class Import:
    """One import statement's edge inside the package."""

    importer: str  # the importing module, dotted (pc_from_image.metrics.normalize)
    imported: str  # the module it imports, dotted (pc_from_image.geometry.bounding_sphere)
    path: str  # the importing file, from the package's parent folder (pc_from_image/metrics/normalize.py)
    line: int  # line of the import statement


def _module_name(path: Path, root: Path, package: str) -> str:
    parts = (package, *path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def package_imports(root: Path, package: str) -> list[Import]:
    """Every import of package's own modules, in every file under root (the package's folder)."""
    files = sorted(root.rglob("*.py"))
    modules = {_module_name(f, root, package) for f in files}
    found = []
    for path in files:
        module = _module_name(path, root, package)
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: `from . import x`, `from ..a import b`
                    base = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                # `from pkg import sub` imports the module pkg.sub when there is one, else a name of pkg
                targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source for a in node.names]
                targets = list(dict.fromkeys(targets))  # `from m import a, b`: one edge to m
            else:
                continue
            shown = path.relative_to(root.parent).as_posix()
            found += [Import(module, t, shown, node.lineno) for t in targets if t == package or t.startswith(package + ".")]
    return found


def layer_of(module: str, package: str) -> str | None:
    """pc_from_image.data.adapters.folder -> "data"; the root package itself -> None."""
    parts = module.split(".")
    return parts[1] if parts[0] == package and len(parts) > 1 else None


def _matches(module: str, prefix: str, package: str) -> bool:
    full = f"{package}.{prefix}"
    return module == full or module.startswith(full + ".")


def violations(imports: list[Import], may_import: dict[str, set[str]], package: str, pending=()) -> list[str]:
    """One line per import that goes up (or sideways to a package the table does not allow).

    The root package (``__version__`` and the lazy public names) may be imported by everyone; its
    own ``__init__`` imports nothing at module level. pending: (importer, imported) prefixes skipped.
    """
    out = []
    for imp in imports:
        src, dst = layer_of(imp.importer, package), layer_of(imp.imported, package)
        if dst is None or src == dst:
            continue
        if any(_matches(imp.importer, a, package) and _matches(imp.imported, b, package) for a, b in pending):
            continue
        where = f"{imp.path}:{imp.line}: {imp.importer} imports {imp.imported}"
        if src not in may_import:
            out.append(f"{where}: {package}.{src} has no place in MAY_IMPORT")
        elif dst not in may_import[src]:
            allowed = f"only {', '.join(sorted(may_import[src]))}" if may_import[src] else "no other package"
            out.append(f"{where}: {src} may import {allowed}")
    return out


def test_every_package_has_a_place_in_the_table():
    names = {p.stem if p.is_file() else p.name for p in PACKAGE_DIR.iterdir() if p.suffix == ".py" or (p / "__init__.py").is_file()}
    names.discard("__init__")
    assert sorted(names - set(MAY_IMPORT)) == [], "give each new package its layer in MAY_IMPORT"
    assert sorted(set(MAY_IMPORT) - names) == [], "MAY_IMPORT names a package that no longer exists"


def test_the_table_is_a_layer_order_with_the_issue_rules():
    for name, lower in MAY_IMPORT.items():
        assert lower <= set(MAY_IMPORT), f"{name}: unknown packages {sorted(lower - set(MAY_IMPORT))}"
    done: set[str] = set()
    while len(done) < len(MAY_IMPORT):  # peel off layers whose lower packages are all placed: no cycle
        ready = {name for name, lower in MAY_IMPORT.items() if name not in done and lower <= done}
        assert ready, f"MAY_IMPORT has a cycle among {sorted(set(MAY_IMPORT) - done)}"
        done |= ready
    loosened = [(a, b) for a, b in ISSUE_RULES if b in MAY_IMPORT[a]]
    assert loosened == [], f"MAY_IMPORT allows what issue 14 forbids: {loosened}"


def test_imports_point_down():
    found = violations(package_imports(PACKAGE_DIR, PACKAGE), MAY_IMPORT, PACKAGE, pending=PENDING)
    assert found == [], "imports from a lower layer to a higher one:\n" + "\n".join(found)


@pytest.mark.parametrize(
    "pair", [pytest.param(pair, id="->".join(pair), marks=pytest.mark.xfail(strict=False, reason=why)) for pair, why in PENDING.items()]
)
def test_pending_import_is_gone(pair):
    importer, imported = pair
    left = [
        f"{i.path}:{i.line}: {i.importer} imports {i.imported}"
        for i in package_imports(PACKAGE_DIR, PACKAGE)
        if _matches(i.importer, importer, PACKAGE) and _matches(i.imported, imported, PACKAGE)
    ]
    assert left == [], "still there:\n" + "\n".join(left)


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checker_names_both_modules_of_an_upward_import(tmp_path):
    pkg = tmp_path / "pkg"
    _write(pkg, {
        "__init__.py": "VERSION = '1'\n",
        "low/__init__.py": "",
        "low/lazy.py": "def f():\n    from pkg.high.top import g  # inside a function: still a dependency\n    return g\n",
        "low/plain.py": "import pkg.high.top as top\n",
        "low/sub.py": "from pkg.high import top\n",
        "low/fine.py": "from pkg import VERSION\nfrom pkg.low import plain\nfrom . import sub\n",
        "high/__init__.py": "",
        "high/top.py": "from ..low import fine\n\ndef g():\n    return fine\n",
        "extra/__init__.py": "from pkg.low import fine\n",
    })
    table = {"low": set(), "high": {"low"}}
    found = violations(package_imports(pkg, "pkg"), table, "pkg")
    assert found == [
        "pkg/extra/__init__.py:1: pkg.extra imports pkg.low.fine: pkg.extra has no place in MAY_IMPORT",
        "pkg/low/lazy.py:2: pkg.low.lazy imports pkg.high.top: low may import no other package",
        "pkg/low/plain.py:1: pkg.low.plain imports pkg.high.top: low may import no other package",
        "pkg/low/sub.py:1: pkg.low.sub imports pkg.high.top: low may import no other package",
    ]
    assert violations(package_imports(pkg, "pkg"), table, "pkg", pending=[("low", "high"), ("extra", "low")]) == []
