"""Checks that every number a chapter's prose quotes with a unit is printed by that chapter's code.

One job: keep a notebook's markdown and its outputs in agreement. ``quantities(text)``
finds the quantities of a markdown text -- a number (digits, or a number word such as
"ten" or "half a" before a unit of measure) followed by a unit ("1.4 deg", "15°",
"80-85 %", "400 trials", "12-dimensional", "2x", "half a pixel"), and the
order-of-magnitude words for sizes ("in the gigabyte range") -- leaving out LaTeX math,
inline code, links, HTML and the References section. ``unbacked(notebook)`` lists the
quantities of a notebook's markdown cells that nothing in the notebook backs. A quantity
is backed by

* an **output** of the notebook (stream text, ``text/plain`` that is not a figure's or a
  widget's repr, ``text/markdown``, ``text/html``) that prints the same value at the
  prose's precision ("1.4" is backed by a printed 1.44, not by 1.46; an integer "15" by
  14.5 up to 15.5) with a unit of the same kind on the same output line or on the first
  line of that output (a table's header); a magnitude word ("gigabyte") is backed by a
  printed size from one to a thousand of that unit ("under a megabyte": a printed size
  below one, "over a gigabyte": above one). The paper's figures are no
  exception: a chapter that quotes the paper prints the paper's numbers beside its own;
* a numeric **literal of the notebook's code** (the settings a chapter chooses, e.g.
  ``tip_load=0.2`` backs "a 0.2 N tip load"), compared exactly, without rounding;
* a short, explicit list of **given** quantities passed by the caller (a physical
  constant, say), which the caller keeps with its reason.

Ranges ("1.39-1.56 deg", "15 to 20 units") are two quantities, each checked; equation,
section, figure and chapter numbers carry no unit and are never quantities.

``contradictions(notebook)`` checks the sentences that compare two quoted quantities of one
kind: "A is larger / smaller than B", "A, the same as B", "falls from A to B", and a target
check ("the 50 ms budget is met: 20.6 ms") must agree with the values as written
(``comparisons(text)`` finds them; a sentence it cannot read, e.g. with a negation between
the two, is left out). With ``unbacked`` this checks such a sentence against the printed
numbers: both quantities are printed, and the comparison holds between them.

``numbering_problems(notebook)`` keeps one segment numbering for readers: prose names a
segment "segment 2" (1 = proximal), never "the second segment" (which invites a 0-based
index printed next to it), and neither prose nor outputs print a segment 0.

Examples
--------
>>> [(q.value, q.family) for q in quantities("errors of 1.4-2.0 deg after 400 trials")]
[(1.4, 'angle'), (2.0, 'angle'), (400.0, 'trials')]
>>> nb = {"cells": [
...     {"cell_type": "markdown", "source": "The error is 1.4 deg, and 12 dims suffice."},
...     {"cell_type": "code", "source": "print(x)", "outputs": [
...         {"output_type": "stream", "name": "stdout", "text": "median error 1.44 deg\\n"}]}]}
>>> [q.text for q in unbacked(nb)]
['12 dims']
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass
from types import MappingProxyType

__all__ = ["Comparison", "Quantity", "UNITS", "comparisons", "contradictions", "notebook_code_literals",
           "numbering_problems", "output_lines", "quantities", "unbacked"]

UNITS = MappingProxyType({
    # angles
    "deg": "angle", "degree": "angle", "degrees": "angle", "°": "angle", "rad": "angle",
    # percentages and the stability slope
    "%": "percent", "percent": "percent", "per cent": "percent", "%/px": "percent/px",
    # image sizes
    "px": "pixel", "pixel": "pixel", "pixels": "pixel", "edge pixels": "pixel",
    # lengths, times, sizes, forces, masses, stiffness
    "mm": "length", "cm": "length", "µm": "length",
    "ms": "time", "s": "time", "sec": "time", "second": "time", "seconds": "time", "min": "time",
    "minute": "time", "minutes": "time", "µs": "time", "us": "time",
    "B": "memory", "bytes": "memory", "kB": "memory", "KB": "memory", "MB": "memory", "GB": "memory",
    "TB": "memory", "KiB": "memory", "MiB": "memory", "GiB": "memory", "TiB": "memory",
    "N": "force", "g": "mass", "GPa": "pressure", "N m/rad": "stiffness", "N m^2": "stiffness",
    # rates and ratios
    "frames/s": "rate", "fr/s": "rate", "x": "ratio", "×": "ratio", "times": "ratio", "-fold": "ratio",
    # counts that results are made of
    "frames": "frames", "frame": "frames", "stereo frames": "frames",
    "samples": "samples", "sample": "samples", "segment samples": "samples",
    "trials": "trials", "trial": "trials", "views": "views", "view": "views",
    "configurations": "configurations", "settles": "settles", "steps": "steps",
    "eigen-features": "dims", "dims": "dims", "dimensions": "dims", "dimensional": "dims",
    "-dimensional": "dims", "-D": "dims", "components": "dims",
    "bins": "bins", "bin": "bins", "nodes": "nodes", "entries": "entries",
    "permutations": "permutations", "splits": "permutations", "images": "images",
    "votes": "votes", "vote": "votes", "clusters": "clusters", "holes": "holes", "hole": "holes",
})
"""Unit words and symbols a quantity may carry, mapped to their kind (read-only)."""

_MEMORY_BYTES = MappingProxyType({
    "B": 1, "bytes": 1, "kB": 1e3, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12,
    "KiB": 2**10, "MiB": 2**20, "GiB": 2**30, "TiB": 2**40,
    "kilobyte": 1e3, "megabyte": 1e6, "gigabyte": 1e9, "terabyte": 1e12, "petabyte": 1e15,
})

_NUMBER_WORDS = MappingProxyType({
    "half a": 0.5, "half": 0.5, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6,
    "seven": 7, "eight": 8, "nine": 9, "ten": 10, "eleven": 11, "twelve": 12, "a dozen": 12,
    "dozen": 12, "fifteen": 15, "twenty": 20, "thirty": 30, "forty": 40, "fifty": 50,
    "a hundred": 100, "hundred": 100, "a thousand": 1000, "thousand": 1000,
})

_MEASURES = frozenset({"angle", "percent", "percent/px", "pixel", "length", "time", "memory", "force",
                       "mass", "pressure", "stiffness", "rate", "ratio"})
"""Kinds of unit a number word ("ten degrees", "half a pixel") may measure; counts ("one frame") are
not quantities when written in words."""

_NUM = r"[-−+±]?(?:\d+(?:\.\d+)?(?:e[-+−]?\d+)?|\.\d+)"
_UNIT_ALTS = tuple(sorted((re.escape(u) for u in UNITS), key=len, reverse=True))
_UNIT_RE = "(?:" + "|".join(_UNIT_ALTS) + ")"
_WORD_ALTS = tuple(sorted((re.escape(w) for w in _NUMBER_WORDS), key=len, reverse=True))
_WORD_RE = r"\b(?:" + "|".join(_WORD_ALTS) + r")\b"
_MAGNITUDE_RE = re.compile(r"\b(kilobyte|megabyte|gigabyte|terabyte|petabyte)s?\b", re.IGNORECASE)
# a unit must end at a word boundary unless it is a symbol; a following number means "640 x 480"
_AFTER_UNIT = r"(?![\w-])(?!\s*\d)(?!\.\d)(?!\s+of\s+freedom)"
_QTY_RE = re.compile(
    rf"(?P<num>{_NUM}|{_WORD_RE})"
    rf"(?:\s*(?:-|–|to|and|or|/|,)\s*(?P<num2>{_NUM}))?"
    rf"(?P<sep>\s?|-)(?P<unit>{_UNIT_RE}){_AFTER_UNIT}",
    re.IGNORECASE)
_MAGNITUDE_BOUND = re.compile(r"\b(under|below|less than|over|above|more than)\s+(?:about\s+)?an?\s+\w*\s*$",
                              re.IGNORECASE)
_OUT_NUM_RE = re.compile(rf"(?<![\w.]){_NUM}(?![\w.]*\d)")
_REF_BEFORE = re.compile(r"(?:eqs?\.|figs?\.|sec\.|chapters?|notebooks?|section|sections|table|"
                         r"cell|cells|step|steps|segments?|seg|row|rows|column|columns|\[|\(C)\s*$",
                         re.IGNORECASE)
_CASE_SENSITIVE = frozenset({"B", "N", "g", "s", "x", "kB", "KB", "MB", "GB", "TB", "KiB", "MiB", "GiB",
                             "TiB", "min", "ms", "us"})


@dataclass(frozen=True)
class Quantity:
    """A number with a unit quoted in prose (or a magnitude word such as "gigabyte").

    Parameters
    ----------
    text : str
        The words as written, e.g. ``"1.4 deg"``.
    value : float
        The number (for a magnitude word: its size in bytes).
    decimals : int
        Digits after the decimal point as written (the precision to compare at).
    family : str
        The unit's kind (``UNITS``), or ``"magnitude"`` for a size word.
    unit : str
        The unit as written.
    sentence : str
        The sentence it stands in.

    Examples
    --------
    >>> q = quantities("The median error is 1.40 deg.")[0]
    >>> q.value, q.decimals, q.family, q.unit
    (1.4, 2, 'angle', 'deg')
    """

    text: str
    value: float
    decimals: int
    family: str
    unit: str
    sentence: str


def _strip_markdown(text: str) -> str:
    """Markdown without the parts whose numbers are not quantities: math, code, links, references."""
    text = re.split(r"^#+\s*References\b", text, flags=re.MULTILINE | re.IGNORECASE)[0]
    text = re.sub(r"\$\$.*?\$\$", " ", text, flags=re.DOTALL)
    text = re.sub(r"(?<!\\)\$.*?(?<!\\)\$", " ", text, flags=re.DOTALL)
    text = re.sub(r"```.*?```", " ", text, flags=re.DOTALL)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    text = re.sub(r"<[^>]+>", " ", text)
    return text


def _number(token: str) -> tuple[float, int]:
    token = token.strip().replace("−", "-").replace("±", "").lstrip("+")
    word = token.lower()
    if word in _NUMBER_WORDS:
        return float(_NUMBER_WORDS[word]), 0
    mantissa = token.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return float(token.replace("−", "-")), decimals


def _unit_family(unit: str) -> str | None:
    if unit in UNITS:
        return UNITS[unit]
    lower = {u.lower(): f for u, f in UNITS.items() if u not in _CASE_SENSITIVE}
    return lower.get(unit.lower())


def _sentences(text: str):
    start = 0
    for m in re.finditer(r"(?<=[.!?:;])\s+(?=[A-Z(*$])|\n\s*\n|\n\s*[*-]\s", text):
        yield start, text[start:m.start()]
        start = m.end()
    yield start, text[start:]


def quantities(text: str) -> list[Quantity]:
    """The quantities a markdown text quotes: numbers with a unit and size words.

    Parameters
    ----------
    text : str
        Markdown (LaTeX math, inline code, links and a References section are ignored).

    Returns
    -------
    list of Quantity
        In order of appearance; a range gives one quantity per end.

    Examples
    --------
    >>> [q.text for q in quantities("eq. (19) at 0.5 px; $\\\\sigma = 2$ bins; a 12-dimensional space")]
    ['0.5 px', '12-dimensional']
    >>> [(q.family, q.value) for q in quantities("already in the gigabyte range")]
    [('magnitude', 1000000000.0)]
    """
    clean = _strip_markdown(text)
    out = []
    for _start, sentence in _sentences(clean):
        for m in _QTY_RE.finditer(sentence):
            unit = m.group("unit")
            family = _unit_family(unit)
            if family is None or (unit in _CASE_SENSITIVE and unit not in UNITS):
                continue
            if unit in _CASE_SENSITIVE and m.group("unit") != unit:
                continue
            before = sentence[:m.start()]
            if _REF_BEFORE.search(before):
                continue
            if m.group("sep") == "" and unit.lower() in {"x", "s", "g", "n", "b"} and not \
                    re.match(r"\d", m.group("num")):
                continue
            if re.search(r"[\w.]$", before) and not before.endswith(("±", "−", "-", "+")):
                continue  # part of a word or a longer number
            if re.match(_WORD_RE, m.group("num"), re.IGNORECASE) and family not in _MEASURES:
                continue  # "one frame", "three views": counts in words are not results
            for token in (m.group("num"), m.group("num2")):
                if token is None:
                    continue
                try:
                    value, decimals = _number(token)
                except ValueError:
                    continue
                out.append(Quantity(m.group(0).strip(), abs(value), decimals, family, unit,
                                    sentence.strip()))
        for m in _MAGNITUDE_RE.finditer(sentence):
            size = _MEMORY_BYTES[m.group(1).lower()]
            out.append(Quantity(m.group(0), float(size), 0, "magnitude", m.group(1), sentence.strip()))
    return out


def _cell_source(cell) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def output_lines(notebook: dict) -> list[tuple[str, str]]:
    """Every printed line of a notebook's outputs, with the first line of its output.

    Parameters
    ----------
    notebook : dict
        The notebook's JSON.

    Returns
    -------
    list of tuple of str
        ``(line, first line of the same output)``: stream text, ``text/plain`` that is
        not a figure's repr, ``text/markdown`` and ``text/html``.

    Examples
    --------
    >>> nb = {"cells": [{"cell_type": "code", "source": "", "outputs": [
    ...     {"output_type": "stream", "name": "stdout", "text": "error [deg]\\n1.5\\n"}]}]}
    >>> output_lines(nb)
    [('error [deg]', 'error [deg]'), ('1.5', 'error [deg]')]
    """
    lines = []
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        for out in cell.get("outputs", []):
            texts = []
            if out.get("output_type") == "stream":
                texts.append(out.get("text", ""))
            data = out.get("data", {})
            if "image/png" not in data and "text/plain" in data and \
                    "application/vnd.jupyter.widget-view+json" not in data:
                texts.append(data["text/plain"])
            for mime in ("text/markdown", "text/html"):
                if mime in data:
                    texts.append(data[mime])
            for text in texts:
                text = "".join(text) if isinstance(text, list) else text
                rows = [r for r in text.splitlines() if r.strip()]
                lines += [(r, rows[0]) for r in rows]
    return lines


_PLOT_CALLS = frozenset({
    "subplots", "figure", "add_subplot", "subplot", "plot", "scatter", "bar", "barh", "hist", "imshow",
    "text", "annotate", "legend", "axhline", "axvline", "axhspan", "axvspan", "fill_between", "errorbar",
    "pcolormesh", "tight_layout", "view_init", "set_box_aspect", "colorbar", "savefig", "step",
    "set_printoptions", "round", "arange", "linspace", "reshape", "zeros", "ones", "full", "sum", "mean",
    "median", "percentile", "stack", "concatenate", "range", "tile", "repeat", "sleep",
})
_PLOT_KEYWORDS = frozenset({
    "figsize", "fontsize", "dpi", "alpha", "lw", "linewidth", "ms", "markersize", "s", "zorder", "size",
    "pad", "width", "height", "ncols", "nrows", "loc", "bbox_to_anchor", "markerscale", "axis", "decimals",
    "precision", "width_ratios", "height_ratios", "elev", "azim", "zoom", "n_show", "number", "repeat",
    "shift", "start",
})


def _code_constants(tree) -> list[float]:
    """Numeric constants of a parsed cell, except figure plumbing, array shaping and f-string specs."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            skip.update(id(n) for n in ast.walk(node))
        elif isinstance(node, ast.Subscript):
            skip.update(id(n) for n in ast.walk(node.slice))
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in _PLOT_CALLS or name.startswith("set_"):
                skip.update(id(n) for n in ast.walk(node))
            for kw in node.keywords:
                if kw.arg in _PLOT_KEYWORDS:
                    skip.update(id(n) for n in ast.walk(kw.value))
    return [float(node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and id(node) not in skip
            and isinstance(node.value, (int, float)) and not isinstance(node.value, bool)]


def notebook_code_literals(notebook: dict) -> set[float]:
    """The numeric literals of a notebook's code cells: the settings the chapter chooses.

    Figure plumbing (sizes, fonts, subplot grids), array shaping (``arange``, indices)
    and the digits of f-string format specs are not settings and are left out.

    Parameters
    ----------
    notebook : dict
        The notebook's JSON.

    Returns
    -------
    set of float
        The numbers (``1e-3`` and ``0.001`` alike).

    Examples
    --------
    >>> cell = {"cell_type": "code", "source": "f(x, 0.2, n=40)\\nplt.subplots(1, 3, figsize=(9, 4))"}
    >>> sorted(notebook_code_literals({"cells": [cell]}))
    [0.2, 40.0]
    """
    values = set()
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        lines = [ln for ln in _cell_source(cell).splitlines() if not ln.lstrip().startswith(("%", "!"))]
        try:
            tree = ast.parse("\n".join(lines))
        except SyntaxError:
            continue
        values.update(abs(v) for v in _code_constants(tree))
    return values


def _families_in(line: str) -> set[str]:
    """Unit kinds a printed line shows: after a number ("1.5 deg") or in brackets ("[deg]")."""
    found = set()
    pattern = rf"(?:(?<=\d)|(?<=\d )|(?<=[\[(])|(?<=[\[(] )){_UNIT_RE}(?![A-Za-z])"
    for m in re.finditer(pattern, line):
        family = _unit_family(m.group(0))
        if family is not None and (m.group(0) not in _CASE_SENSITIVE or m.group(0) in UNITS):
            found.add(family)
    if re.search(r"\d+(?:\.\d+)?-D\b", line):
        found.add("dims")
    return found


def _printed(lines) -> list[tuple[float, str, set[str]]]:
    """``(value, line, unit kinds)`` of every printed number.

    A number printed with its unit ("10 %") is of that unit's kind only; a bare number
    takes the kinds its line or its output's header shows ("[deg]", "1.5 deg").
    """
    out = []
    unit_after = re.compile(rf"\s?({_UNIT_RE})(?![A-Za-z])")
    for line, header in lines:
        kinds = _families_in(line) | _families_in(header)
        for m in _OUT_NUM_RE.finditer(line):
            try:
                value = float(m.group(0).replace("−", "-").replace("±", ""))
            except ValueError:
                continue
            unit = unit_after.match(line, m.end())
            family = _unit_family(unit.group(1)) if unit else None
            if unit and unit.group(1) in _CASE_SENSITIVE and unit.group(1) not in UNITS:
                family = None
            out.append((value, line, {family} if family else kinds))
    return out


def _printed_sizes(lines) -> list[float]:
    sizes = []
    units = "|".join(sorted((re.escape(u) for u in _MEMORY_BYTES if len(u) <= 5), key=len, reverse=True))
    for line, _ in lines:
        for m in re.finditer(rf"({_NUM})\s*({units})\b", line):
            sizes.append(abs(float(m.group(1).replace("−", "-"))) * _MEMORY_BYTES[m.group(2)])
    return sizes


def _matches(q: Quantity, value: float) -> bool:
    tol = 0.5 * 10.0 ** (-q.decimals) + 1e-9 * max(1.0, abs(q.value))
    return abs(abs(value) - q.value) <= tol


def unbacked(notebook: dict, given=()) -> list[Quantity]:
    """The quantities of a notebook's markdown that neither its outputs nor its code back.

    Parameters
    ----------
    notebook : dict
        The notebook's JSON (with its committed outputs).
    given : iterable of str
        Quantities accepted without an output, as written (e.g. ``"60 GPa"``); the caller
        keeps them with a reason.

    Returns
    -------
    list of Quantity
        Every quantity that no output prints and no code literal sets.

    Examples
    --------
    >>> nb = {"cells": [{"cell_type": "markdown", "source": "A 2 N load; the paper reports 4.3 % at 0.5 px."},
    ...                  {"cell_type": "code", "source": "print(PAPER)", "outputs": [{"output_type": "stream",
    ...                   "name": "stdout", "text": "paper: PD 4.3 % at 0.5 px"}]}]}
    >>> [q.text for q in unbacked(nb)]
    ['2 N']
    >>> [q.text for q in unbacked(nb, given=["2 N"])]
    []
    """
    lines = output_lines(notebook)
    printed = _printed(lines)
    sizes = _printed_sizes(lines)
    literals = notebook_code_literals(notebook)
    given = {g.strip() for g in given}
    missing = []
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") != "markdown":
            continue
        for q in quantities(_cell_source(cell)):
            if q.text in given:
                continue
            if q.family == "magnitude":
                bound = _MAGNITUDE_BOUND.search(q.sentence[:q.sentence.find(q.text)])
                if bound is None:
                    ok = any(q.value <= s < 1000 * q.value for s in sizes)
                elif bound.group(1).lower() in ("under", "below", "less than"):
                    ok = any(s < q.value for s in sizes)
                else:
                    ok = any(s > q.value for s in sizes)
                if not ok:
                    missing.append(q)
                continue
            if any(_matches(q, v) and q.family in kinds for v, _, kinds in printed):
                continue
            if any(math.isclose(q.value, v, rel_tol=1e-12, abs_tol=1e-12) for v in literals):
                continue
            missing.append(q)
    return missing


_ORDINAL_SEGMENT = re.compile(r"\b(first|second|third|fourth|fifth|sixth)\s+segment\b", re.IGNORECASE)
_SEGMENT_ZERO = re.compile(r"\bseg(?:ment)?s?(?:\(s\))?\s*\[?\s*0\b(?![.,]\d)")


def numbering_problems(notebook: dict) -> list[str]:
    """Where a notebook's prose or outputs break the 1-based segment numbering.

    Parameters
    ----------
    notebook : dict
        The notebook's JSON.

    Returns
    -------
    list of str
        One message per ordinal segment name in the prose ("second segment": write
        "segment 2") and per "segment 0" in prose or outputs.

    Examples
    --------
    >>> nb = {"cells": [{"cell_type": "markdown", "source": "The second segment bends."},
    ...                 {"cell_type": "code", "source": "", "outputs": [
    ...                     {"output_type": "stream", "name": "stdout", "text": "contact on segment(s) [0]"}]}]}
    >>> for problem in numbering_problems(nb):
    ...     print(problem)
    prose says 'second segment': write 'segment N' (1 = proximal)
    output prints a segment 0: 'contact on segment(s) [0]'
    """
    problems = []
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "markdown":
            text = _strip_markdown(_cell_source(cell))
            problems += [f"prose says {m.group(0)!r}: write 'segment N' (1 = proximal)"
                         for m in _ORDINAL_SEGMENT.finditer(text)]
            problems += [f"prose names a segment 0: {m.group(0)!r}" for m in _SEGMENT_ZERO.finditer(text)]
    problems += [f"output prints a segment 0: {line!r}" for line, _ in output_lines(notebook)
                 if _SEGMENT_ZERO.search(line)]
    return problems


# ---------------------------------------------------------------- comparison sentences

_LARGER = r"larger|greater|higher|bigger|longer|more\s+than|above|exceeds|exceeding|beyond"
_SMALLER = r"smaller|lower|less|fewer|shorter|below|under|beneath"
_SAME = r"the\s+same\s+as|same\s+as|equal\s+to|equals|identical\s+to|matches|matching"
_BETWEEN = re.compile(rf"^[^.;]{{0,30}}?\b(?P<word>{_LARGER}|{_SMALLER}|{_SAME})\b[^.;]{{0,30}}$", re.IGNORECASE)
_NEGATION = re.compile(r"\b(?:not|no|never|nor|hardly|barely)\b", re.IGNORECASE)
_FROM_TO = re.compile(r"\b(?P<verb>fall|falls|fell|falling|drop|drops|dropped|decrease[sd]?|shrinks?|shrank|cuts?|"
                      r"lowers?|lowered|rises?|rose|rising|grows?|grew|growing|increase[sd]?|raises?|raised)\b"
                      r"[^.;]{0,60}?\bfrom\s*$", re.IGNORECASE)
_TO = re.compile(r"^\s*(?:\([^)]*\)\s*)?(?:down\s+|up\s+)?to\s*$", re.IGNORECASE)
_TARGET_BEFORE = re.compile(r"\b(?P<word>target|budget|limit|goal|bound|at\s+most|at\s+least|within|"
                            r"under|below|above|over)\b[^.;:,\d]{0,12}$|(?P<sym><=|>=|≤|≥|<|>)\s*$", re.IGNORECASE)
_TARGET_AFTER = re.compile(r"^\s*(?:target|budget|limit|goal|bound)\b", re.IGNORECASE)
_VERDICT = re.compile(r"\b(?P<no>not\s+met|missed|misses|fails?|failed)\b|\b(?P<yes>met|meets|reached|within)\b",
                      re.IGNORECASE)
_RISING = re.compile(r"^(?:rises?|rose|rising|grows?|grew|growing|increase[sd]?|raises?|raised)$", re.IGNORECASE)


@dataclass(frozen=True)
class Comparison:
    """A sentence's claim about two quantities of one kind.

    Parameters
    ----------
    kind : {"larger", "smaller", "same", "met", "not met"}
        What the sentence says of ``first`` against ``second``; for "met" / "not met",
        ``first`` is the measured figure and ``second`` the target.
    first, second : Quantity
        The two quantities, as written.
    higher_is_better : bool
        For a target: whether meeting it means reaching at least ``second`` (a rate, "at
        least") instead of at most.
    sentence : str
        The sentence.

    Examples
    --------
    >>> (c,) = comparisons("Gravity alone costs 0.97 deg, more than the 0.5 deg of the trackers.")
    >>> c.kind, c.first.value, c.second.value, c.holds()
    ('larger', 0.97, 0.5, True)
    """

    kind: str
    first: Quantity
    second: Quantity
    higher_is_better: bool
    sentence: str

    def holds(self) -> bool:
        """Whether the values as written agree with the sentence.

        Returns
        -------
        bool
            "larger" / "smaller": strictly so as written; "same": equal at the coarser of
            the two precisions; "met" / "not met": the measured figure is (not) on the
            target's good side.
        """
        a, b = self.first.value, self.second.value
        if self.kind == "larger":
            return a > b
        if self.kind == "smaller":
            return a < b
        if self.kind == "same":
            return abs(a - b) <= 0.5 * 10.0 ** (-min(self.first.decimals, self.second.decimals)) + 1e-12
        ok = a >= b if self.higher_is_better else a <= b
        return ok if self.kind == "met" else not ok


def _located(sentence: str, qs: list[Quantity]) -> list[tuple[int, int, Quantity]]:
    """``(start, end, quantity)`` in the sentence, in order (both ends of a range share a span)."""
    out, pos, previous = [], 0, None
    for q in qs:
        if previous is not None and q.text == previous.text and _QTY_RE.fullmatch(q.text).group("num2"):
            out.append((*out[-1][:2], q))  # the second end of a range: the same span
            previous = None
            continue
        i = sentence.find(q.text, pos)
        if i < 0:
            continue
        out.append((i, i + len(q.text), q))
        pos, previous = i + len(q.text), q
    return out


def _word_kind(word: str) -> str:
    w = re.sub(r"\s+", " ", word.lower())
    if re.fullmatch(_LARGER, w, re.IGNORECASE):
        return "larger"
    if re.fullmatch(_SMALLER, w, re.IGNORECASE):
        return "smaller"
    return "same"


def _target_comparison(sentence, spans, higher_default) -> Comparison | None:
    verdict = _VERDICT.search(sentence)
    if verdict is None or len(spans) != 2 or spans[0][2].family != spans[1][2].family:
        return None
    tagged = []
    for start, end, q in spans:
        before = _TARGET_BEFORE.search(sentence[max(0, start - 40):start])
        after = _TARGET_AFTER.match(sentence[end:end + 30])
        if before or after:
            tagged.append((q, before))
    if len(tagged) != 1:
        return None
    target, before = tagged[0]
    measured = spans[1][2] if target is spans[0][2] else spans[0][2]
    word = (before.group("word") or before.group("sym") or "").lower() if before else ""
    if word in ("at least", ">=", "≥", "above", "over", ">"):
        higher = True
    elif word in ("at most", "<=", "≤", "within", "under", "below", "<"):
        higher = False
    else:
        higher = higher_default(target.family)
    kind = "not met" if verdict.group("no") else "met"
    return Comparison(kind, measured, target, higher, sentence)


def comparisons(text: str) -> list[Comparison]:
    """The sentences of a markdown text that compare two quoted quantities of one kind.

    Read are: two neighbouring quantities of one kind with a comparison word between them
    ("A is larger / smaller / the same as B", "A, below B", ...); "falls / grows ... from A to
    B"; and a sentence that says a target is met or not met with exactly two quantities of one
    kind, one of them named the target ("budget", "limit", "at most", "<=", ...). A target of
    a rate is met from above, any other from below, unless the sentence says "at least" /
    "at most". A negation between two quantities ("not larger") leaves the pair out.

    Parameters
    ----------
    text : str
        Markdown (as for ``quantities``).

    Returns
    -------
    list of Comparison
        In order of appearance.

    Examples
    --------
    >>> [(c.kind, c.holds()) for c in comparisons("The error falls from 2.2 deg to 1.4 deg.")]
    [('larger', True)]
    >>> [(c.kind, c.holds()) for c in comparisons("The 50 ms budget is met: a settle takes 20.6 ms.")]
    [('met', True)]
    >>> comparisons("The error is not larger than 2 deg at 1 deg of turn.")
    []
    """
    by_sentence: dict = {}
    for q in quantities(text):
        by_sentence.setdefault(q.sentence, []).append(q)
    out = []
    for sentence, qs in by_sentence.items():
        spans = [s for s in _located(sentence, qs) if s[2].family != "magnitude"]
        found = []
        for (s1, e1, a), (s2, _, b) in zip(spans, spans[1:], strict=False):
            if s1 == s2 or a.family != b.family:
                continue
            between = sentence[e1:s2]
            m = _BETWEEN.match(between)
            if m and not _NEGATION.search(between):
                found.append(Comparison(_word_kind(m.group("word")), a, b, False, sentence))
                continue
            verb = _FROM_TO.search(sentence[:s1])
            if verb and _TO.match(between) and not _NEGATION.search(sentence[verb.start():s1]):
                kind = "smaller" if _RISING.match(verb.group("verb")) else "larger"  # of the start against the end
                found.append(Comparison(kind, a, b, False, sentence))
        if not found:
            target = _target_comparison(sentence, spans, lambda family: family == "rate")
            if target is not None:
                found.append(target)
        out += found
    return out


def contradictions(notebook: dict) -> list[Comparison]:
    """The comparison sentences of a notebook's markdown that its quoted numbers contradict.

    Parameters
    ----------
    notebook : dict
        The notebook's JSON.

    Returns
    -------
    list of Comparison
        Every comparison (``comparisons``) whose values as written disagree with it. That the
        values are the printed ones is ``unbacked``'s check.

    Examples
    --------
    >>> nb = {"cells": [{"cell_type": "markdown", "source": "Blur costs 0.02 deg, more than noise's 0.05 deg."}]}
    >>> [(c.kind, c.first.text, c.second.text) for c in contradictions(nb)]
    [('larger', '0.02 deg', '0.05 deg')]
    """
    found = []
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "markdown":
            found += [c for c in comparisons(_cell_source(cell)) if not c.holds()]
    return found
