"""Package-wide conventions, for every public module found by walking ``snakelab`` and the workbook's tools.

The workbook's tools (``notebooks/workbook``: the chapter map, the chapters' checks, the
exercise solutions) are held to the library's conventions although they are not installed.

Checked for each public module (no ``_`` in its dotted name):

* a module docstring whose first line is a one-line sentence (ends with a period) saying
  what the module does;
* ``__all__`` is present, every name in it exists, and every public function and class
  defined in the module is listed in it (nothing public escapes the checks below);
* for every function and class in ``__all__`` defined in the module, and every public method
  and property of those classes: ``numpydoc.validate`` reports none of ``NUMPYDOC_CHECKS``
  (a docstring with a one-line summary ending in a period; a Parameters section naming every
  argument of the signature, no unknown ones, each with a type and a description, or, for a
  parameter shared with another function or class, a reference in double backticks to the one
  that explains it (``x, y`` / "As for ``f``."); a Returns or Yields section with a description
  when the function returns or yields a value);
* every public class has an Examples section with a ``>>>`` doctest; the doctests of every
  module run in CI through pytest's ``--doctest-modules`` on ``snakelab/`` and ``notebooks/``
  (checked here in the pytest configuration).

And for every module, private ones included: no module-level mutable state (no dict, list,
set or writable numpy array bound to a module-level name other than ``__all__``/dunders;
read-only mappings are ``types.MappingProxyType``, memoised data ``functools.lru_cache``),
and no use of another snakelab module's ``_private`` names (neither ``from .x import _y``
nor ``x._y`` on an imported snakelab module; shared checks live in ``_checks``).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import pkgutil
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpydoc.docscrape import get_doc_object
from numpydoc.validate import validate

import snakelab
import workbook

NUMPYDOC_CHECKS = {
    "GL08": "no docstring",
    "SS01": "no summary",
    "SS03": "summary does not end with a period",
    "SS06": "summary longer than one line",
    "PR01": "parameters not documented",
    "PR02": "unknown parameters documented",
    "PR04": "parameter without a type",
    "PR07": "parameter without a description",
    "PR10": "no space before the colon of a parameter",
    "RT01": "no Returns section for a function that returns a value",
    "RT03": "return value without a description",
    "YD01": "no Yields section for a generator",
}

ROOT = Path(__file__).resolve().parent.parent


def _all_modules() -> list[str]:
    names = []
    for package in (snakelab, workbook):
        names += [package.__name__] + [m.name for m in pkgutil.walk_packages(package.__path__, package.__name__ + ".")]
    return sorted(names)


def _is_public(name: str) -> bool:
    return not any(part.startswith("_") for part in name.split("."))


ALL_MODULES = _all_modules()
PUBLIC = [name for name in ALL_MODULES if _is_public(name)]


def _own(module, obj) -> bool:
    """Whether ``obj`` is a function or class defined in ``module`` (not imported into it)."""
    return (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__


def _documented_objects(module) -> list[tuple[str, object]]:
    """``(qualified name, object)`` of every function/class in ``__all__`` and their members."""
    out = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name, None)
        if not _own(module, obj):
            continue
        out.append((f"{module.__name__}.{name}", obj))
        if inspect.isclass(obj):
            for member, value in vars(obj).items():
                if member.startswith("_"):
                    continue
                if inspect.isfunction(value) or isinstance(value, (property, classmethod, staticmethod)):
                    out.append((f"{module.__name__}.{name}.{member}", value))
    return out


def test_the_module_walk_finds_the_package():
    for name in ("snakelab.cache", "snakelab.render", "snakelab.plotting", "snakelab.plotting.stereo",
                 "workbook.prose_check", "workbook.solutions.chapter00"):
        assert name in PUBLIC
    assert "snakelab._checks" not in PUBLIC and "snakelab.__main__" not in PUBLIC


@pytest.mark.parametrize("name", PUBLIC)
def test_module_docstring_states_its_job_in_one_sentence(name):
    doc = inspect.getdoc(importlib.import_module(name))
    assert doc, f"{name} has no module docstring"
    lines = doc.splitlines()
    assert lines[0].strip().endswith("."), (
        f"{name}: the first docstring line is not one sentence: {lines[0]!r}")
    assert len(lines) == 1 or not lines[1].strip(), (
        f"{name}: the first docstring line must stand alone (a blank line after it)")


@pytest.mark.parametrize("name", PUBLIC)
def test_module_has_a_complete_all(name):
    module = importlib.import_module(name)
    assert hasattr(module, "__all__"), f"{name} has no __all__"
    names = list(module.__all__)
    assert len(names) == len(set(names)), f"{name}.__all__ lists a name twice"
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what the module does not define: {missing}"
    public = [n for n, obj in vars(module).items() if not n.startswith("_") and _own(module, obj)]
    unlisted = sorted(set(public) - set(names))
    assert not unlisted, f"{name} defines public functions/classes missing from __all__: {unlisted}"


_REFERENCE = re.compile(r"``([A-Za-z_][\w.]*)``")
_PARAMETER = re.compile(r'Parameter "(\w+)"')


def _resolve(scopes, dotted: str):
    """The class or function ``dotted`` names from the first of ``scopes`` that has it, or None."""
    for base in (*scopes, snakelab, workbook):
        obj = base
        for part in dotted.split("."):
            obj = getattr(obj, part, None)
            if obj is None:
                break
        if inspect.isclass(obj) or inspect.isfunction(obj):
            return obj
    return None


def _explained_elsewhere(obj, scopes, parameter: str, depth: int = 3) -> bool:
    """Whether a docstring that gives ``parameter`` no type or description refers to one that does.

    A shared parameter is explained once: an entry such as ``kernel, epsilon`` with "As
    ``CascadeEstimator``", or a note naming the class that explains them, passes when a
    class or function the docstring names in double backticks documents the parameter
    with a type and a description (itself, or through its own reference). ``scopes`` are
    where a name is looked up first: a method's class, then its module.
    """
    obj = getattr(obj, "fget", None) or getattr(obj, "__func__", obj)
    for dotted in _REFERENCE.findall(inspect.getdoc(obj) or ""):
        target = _resolve(scopes, dotted)
        if target is None or target is obj:
            continue
        for entry in get_doc_object(target)["Parameters"]:
            if parameter not in [n.strip() for n in entry.name.split(",")]:
                continue
            if entry.type and "".join(entry.desc).strip():
                return True
            owner = _resolve([inspect.getmodule(target)], target.__qualname__.rpartition(".")[0])
            if depth > 1 and _explained_elsewhere(target, [c for c in (owner, inspect.getmodule(target)) if c],
                                                  parameter, depth - 1):
                return True
    return False


def _numpydoc_problems(module) -> list[str]:
    problems = []
    for qualname, obj in _documented_objects(module):
        owner = _resolve([module], qualname.removeprefix(module.__name__ + ".").rpartition(".")[0])
        scopes = [c for c in (owner, module) if c is not None]
        for code, msg in validate(qualname)["errors"]:
            if code not in NUMPYDOC_CHECKS:
                continue
            if code in ("PR04", "PR07") and (match := _PARAMETER.search(msg)) \
                    and _explained_elsewhere(obj, scopes, match.group(1)):
                continue
            problems.append(f"{qualname}: {code} {msg}")
    return problems


@pytest.mark.parametrize("name", PUBLIC)
def test_public_docstrings_follow_numpydoc(name):
    problems = _numpydoc_problems(importlib.import_module(name))
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_class_has_a_doctest_example(name):
    module = importlib.import_module(name)
    lacking = []
    for qualname, obj in _documented_objects(module):
        if inspect.isclass(obj):
            examples = "\n".join(get_doc_object(obj)["Examples"])
            if ">>>" not in examples:
                lacking.append(qualname)
    assert not lacking, f"public classes without a doctest in an Examples section: {lacking}"


@pytest.mark.parametrize("name", ALL_MODULES)
def test_no_module_level_mutable_state(name):
    module = importlib.import_module(name)
    mutable = []
    for key, value in vars(module).items():
        if key.startswith("__") and key.endswith("__"):
            continue
        if isinstance(value, (dict, list, set, bytearray)):
            mutable.append(f"{key} ({type(value).__name__})")
        elif isinstance(value, np.ndarray) and value.flags.writeable:
            mutable.append(f"{key} (writable array)")
    assert not mutable, f"{name} keeps mutable state at module level: {mutable}"


def _private_uses(module) -> list[str]:
    """``from .x import _y`` and ``x._y`` (``x`` an imported snakelab module) in the module's source."""
    tree = ast.parse(inspect.getsource(module))
    package = module.__name__ if hasattr(module, "__path__") else module.__name__.rpartition(".")[0]
    modules = {}  # local name -> imported snakelab module
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                if node.level else (node.module or "")
            if not base.startswith("snakelab"):
                continue
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append(f"from {base} import {alias.name}")
                elif f"{base}.{alias.name}" in ALL_MODULES:
                    modules[alias.asname or alias.name] = f"{base}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("snakelab") and alias.asname:
                    modules[alias.asname] = alias.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            found.append(f"{modules[node.value.id]}.{node.attr} (line {node.lineno})")
    return found


@pytest.mark.parametrize("name", ALL_MODULES)
def test_no_module_uses_another_modules_private_names(name):
    found = _private_uses(importlib.import_module(name))
    assert not found, f"{name} uses private names of other modules: {found}"


def test_the_private_name_check_finds_both_forms(tmp_path, monkeypatch):
    source = '''"""Uses what it should not."""
    from snakelab import kinematics
    from snakelab.render import _bank
    from snakelab._checks import check_int_range


    def f(configs):
        return kinematics._check_configs(configs), _bank, check_int_range
    '''
    (tmp_path / "uses_private.py").write_text(inspect.cleandoc(source) + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    found = _private_uses(importlib.import_module("uses_private"))
    assert found == ["from snakelab.render import _bank", "snakelab.kinematics._check_configs (line 8)"]
    assert _private_uses(importlib.import_module("snakelab.render")) == []  # _checks' helpers are fine


def test_doctests_of_the_package_run_under_pytest():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "--doctest-modules" in config["addopts"]
    assert "snakelab" in config["testpaths"] and "notebooks" in config["testpaths"]


def test_the_checks_catch_a_badly_documented_module(tmp_path, monkeypatch):
    """The checks above are not vacuous: a module with the usual faults fails each of them."""
    source = '''"""does things
    over two lines"""

    __all__ = ["f", "ghost"]


    def f(x, y):
        """add two numbers"""
        return x + y


    def g(x):
        """Negate x.

        Parameters
        ----------
        x
            A number.
        """
        return -x


    class Thing:
        """A thing.

        Parameters
        ----------
        size : int
            Its size.
        """

        def __init__(self, size):
            self.size = size
    '''
    (tmp_path / "badly_documented.py").write_text(inspect.cleandoc(source) + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("badly_documented")
    monkeypatch.setattr(module, "__all__", ["f", "ghost"])
    with pytest.raises(AssertionError, match="first docstring line"):
        test_module_docstring_states_its_job_in_one_sentence("badly_documented")
    with pytest.raises(AssertionError, match="does not define.*ghost"):
        test_module_has_a_complete_all("badly_documented")
    module.__all__ = ["f", "g", "Thing"]
    with pytest.raises(AssertionError) as info:
        test_public_docstrings_follow_numpydoc("badly_documented")
    for expected in ("f: PR01", "f: RT01", "f: SS03", "g: PR04", "g: RT01"):
        assert expected in str(info.value)
    with pytest.raises(AssertionError, match="without a doctest.*Thing"):
        test_every_public_class_has_a_doctest_example("badly_documented")
    module.__all__ = ["f", "Thing"]
    with pytest.raises(AssertionError, match=r"missing from __all__: \['g'\]"):
        test_module_has_a_complete_all("badly_documented")


def test_a_shared_parameter_explained_once_may_be_referenced(tmp_path, monkeypatch):
    source = '''"""Shared parameters."""

    __all__ = ["f", "g", "h"]


    def f(x, y):
        """Add.

        Parameters
        ----------
        x : int
            A number.
        y : int
            Another.

        Returns
        -------
        int
            The sum.
        """
        return x + y


    def g(x, y):
        """Subtract.

        Parameters
        ----------
        x, y
            As for ``f``.

        Returns
        -------
        int
            The difference.
        """
        return x - y


    def h(x, z):
        """Multiply.

        Parameters
        ----------
        x, z
            As for ``f``.

        Returns
        -------
        int
            The product.
        """
        return x * z
    '''
    (tmp_path / "shared_parameters.py").write_text(inspect.cleandoc(source) + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("shared_parameters")
    problems = _numpydoc_problems(module)
    assert problems == ['shared_parameters.h: PR04 Parameter "z" has no type'], problems
