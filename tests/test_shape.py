"""No class over 15 methods or 400 lines, no function over 60 lines of code.

Read from the source of ``snakelab/`` and the workbook's tools (``notebooks/workbook``) with
``ast``. A function's code lines are the non-blank, non-comment lines from its ``def`` to its
end, without the docstrings of it and of anything defined in it (a nested function counts in
its parent's lines and on its own). A class's lines run from ``class`` to its end; its methods
are the functions defined directly in its body.

``ALLOWED`` lists today's offenders with their size now. The list may only shrink: an offender
that grows past its figure fails, and so does an entry that is now within a limit or no longer
exists (strike it in the same change); lowering a figure after a split keeps it from growing back.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "snakelab").rglob("*.py"), *(ROOT / "notebooks" / "workbook").rglob("*.py")])

MAX_METHODS = 15
MAX_CLASS_LINES = 400
MAX_FUNCTION_CODE_LINES = 60

ALLOWED: dict = {}
"""Today's offenders, ``path::qualified name`` to the sizes over the limits, which may only fall."""


def code_lines(node: ast.AST, source_lines: list[str]) -> int:
    """Lines of code of a definition: non-blank, non-comment, docstrings excluded.

    Parameters
    ----------
    node : ast.AST
        A function or class definition.
    source_lines : list of str
        The lines of the file it is in.

    Returns
    -------
    int
        The count.
    """
    lines = set(range(node.lineno, node.end_lineno + 1))
    for inner in ast.walk(node):
        if isinstance(inner, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Module)):
            body = inner.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                lines -= set(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i in lines if source_lines[i - 1].strip() and not source_lines[i - 1].strip().startswith("#"))


def shapes(source: str) -> dict[str, dict[str, int]]:
    """The sizes of every class and function of a module, by qualified name.

    Parameters
    ----------
    source : str
        The module's source.

    Returns
    -------
    dict of str to dict
        ``{"methods", "lines"}`` for a class, ``{"code_lines"}`` for a function.
    """
    lines = source.splitlines()
    found = {}

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                name = prefix + child.name
                methods = [n for n in child.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
                found[name] = {"methods": len(methods), "lines": child.end_lineno - child.lineno + 1}
                visit(child, name + ".")
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = prefix + child.name
                found[name] = {"code_lines": code_lines(child, lines)}
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def over_the_limits(sizes: dict[str, int]) -> dict[str, int]:
    """The sizes of one definition that exceed the limits.

    Parameters
    ----------
    sizes : dict of str to int
        One entry of ``shapes``.

    Returns
    -------
    dict of str to int
        The subset of ``sizes`` over ``MAX_METHODS``, ``MAX_CLASS_LINES`` or ``MAX_FUNCTION_CODE_LINES``.
    """
    limits = {"methods": MAX_METHODS, "lines": MAX_CLASS_LINES, "code_lines": MAX_FUNCTION_CODE_LINES}
    return {key: value for key, value in sizes.items() if value > limits[key]}


def _offenders() -> dict[str, dict[str, int]]:
    offenders = {}
    for path in SOURCES:
        for name, sizes in shapes(path.read_text(encoding="utf-8")).items():
            if over := over_the_limits(sizes):
                offenders[f"{path.relative_to(ROOT).as_posix()}::{name}"] = over
    return offenders


OFFENDERS = _offenders()


def test_the_measure_excludes_docstrings_comments_and_blank_lines_and_names_nested_definitions():
    source = (
        "class A:\n"
        '    """Doc."""\n'
        "    def f(self):\n"
        '        """Doc\n\n        more."""\n'
        "        # a comment\n"
        "        x = 1\n"
        "\n"
        "        def g():\n"
        "            return x\n"
        "        return g\n"
    )
    assert shapes(source) == {"A": {"methods": 1, "lines": 12}, "A.f": {"code_lines": 5},
                              "A.f.g": {"code_lines": 2}}
    assert over_the_limits({"methods": 16, "lines": 400}) == {"methods": 16}
    assert over_the_limits({"code_lines": 61}) == {"code_lines": 61}


def test_no_class_or_function_over_the_limits_but_the_allowed_ones():
    new = {name: over for name, over in OFFENDERS.items() if name not in ALLOWED}
    assert not new, f"over the limits ({MAX_METHODS} methods, {MAX_CLASS_LINES} lines a class, " \
                    f"{MAX_FUNCTION_CODE_LINES} code lines a function): {new}"


@pytest.mark.parametrize("name", sorted(ALLOWED))
def test_an_allowed_offender_does_not_grow_and_the_list_is_not_stale(name):
    assert name in OFFENDERS, f"{name} is within the limits now (or gone): strike it from ALLOWED"
    now, allowed = OFFENDERS[name], ALLOWED[name]
    assert set(now) <= set(allowed), f"{name} is over the limits in {sorted(set(now) - set(allowed))} too: split it"
    within = sorted(set(allowed) - set(now))
    assert not within, f"{name} is within the limits in {within} now: set ALLOWED to {now}"
    grown = {key: now[key] for key in now if now[key] > allowed[key]}
    assert not grown, f"{name} grew to {grown} (allowed {allowed}): split it instead"
