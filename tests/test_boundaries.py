"""Module boundaries: no snakelab module reaches into another module's private names."""

import ast
from pathlib import Path

import pytest

import snakelab

PACKAGE = Path(snakelab.__file__).parent
MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _resolve(module: str, level: int, here: str, is_package: bool) -> str:
    """Absolute name of a (possibly relative) import inside snakelab."""
    if level == 0:
        return module
    base = here.split(".") if is_package else here.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def private_uses(path: Path) -> list[str]:
    """``module._name`` accesses and ``from module import _name`` imports of OTHER
    snakelab modules in one source file."""
    here = _module_name(path)
    tree = ast.parse(path.read_text(), filename=str(path))
    aliases = {}  # local name -> snakelab module it is bound to
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            src = _resolve(node.module or "", node.level, here, path.name == "__init__.py")
            if not src.startswith("snakelab"):
                continue
            for a in node.names:
                target = f"{src}.{a.name}"
                if (PACKAGE.parent / (target.replace(".", "/") + ".py")).exists() or \
                        (PACKAGE.parent / target.replace(".", "/")).is_dir():
                    aliases[a.asname or a.name] = target  # a module
                elif a.name.startswith("_") and src != here:
                    found.append(f"{here}: from {src} import {a.name}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("snakelab"):
                    aliases[a.asname or a.name.split(".")[0]] = a.asname and a.name or "snakelab"
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")
                and not node.attr.startswith("__") and aliases[node.value.id] != here):
            found.append(f"{here}: {node.value.id}.{node.attr} ({aliases[node.value.id]})")
    return found


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_calls_another_modules_private_names(path):
    assert private_uses(path) == []


def test_the_scan_finds_a_private_call(tmp_path, monkeypatch):
    # the scanner itself: a module calling descriptors._check_sigma is reported
    fake = PACKAGE / "features.py"
    src = "from . import descriptors as D\nx = D._check_sigma(1.0)\nfrom .segmentation import _bbox\n"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: src)
    assert private_uses(fake) == ["snakelab.features: from snakelab.segmentation import _bbox",
                                  "snakelab.features: D._check_sigma (snakelab.descriptors)"]
