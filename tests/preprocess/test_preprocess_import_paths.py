"""The photo preparation lives in pc_from_image.preprocess (below inference and data, issue 14);
the old paths pc_from_image.inference.prepare / .sources / .grabcut re-export every public name."""

from __future__ import annotations

import ast
import importlib
import inspect

import pytest


def _public_definitions(module) -> set[str]:
    """Names the module's own top level defines (def, class, assignment), without a leading underscore."""
    tree = ast.parse(inspect.getsource(module))
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return {n for n in names if not n.startswith("_")}


@pytest.mark.parametrize("name", ["prepare", "sources", "grabcut"])
def test_the_old_path_re_exports_the_same_objects(name):
    new = importlib.import_module(f"pc_from_image.preprocess.{name}")
    old = importlib.import_module(f"pc_from_image.inference.{name}")
    names = _public_definitions(new)
    assert names, name
    missing = sorted(n for n in names if not hasattr(old, n))
    assert missing == [], f"pc_from_image.inference.{name} lacks {missing}"
    assert all(getattr(old, n) is getattr(new, n) for n in names)


def test_the_package_focal_options_is_the_preprocess_one():
    import pc_from_image
    from pc_from_image.preprocess.prepare import FocalOptions

    assert pc_from_image.FocalOptions is FocalOptions
