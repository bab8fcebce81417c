"""The chapters as teaching material: every number quoted in prose is printed by the chapter and a
sentence comparing two of them agrees with them, one segment numbering, a first cell that says what
the chapter needs, a printed summary, two or three exercises with tested solutions, thin code cells,
explorers that show a figure in a static view and no stale widget state.

Every chapter ``NN-*.ipynb`` is checked, so chapters added later are held to the same rules; a chapter
that cannot follow them yet is listed in ``PENDING`` with the reason.
"""

import ast
import importlib
import json
import re

import pytest

from workbook import NOTEBOOK_PATTERN, REPO_ROOT
from workbook.notebook_hygiene import (
    WIDGET_VIEW,
    long_functions,
    shown_widget_models,
    stale_widget_models,
    strip_stale_widgets,
)
from workbook.prose_check import contradictions, numbering_problems, output_lines, unbacked

CHAPTERS = sorted(p for p in (REPO_ROOT / "notebooks").glob("*.ipynb") if NOTEBOOK_PATTERN.match(p.name))

PENDING: dict[str, str] = {}
"""Chapter file -> why it does not follow these rules yet (none)."""

GIVEN = {
    "07-paper-experiments.ipynb": (),
}
"""Chapter file -> quantities its prose may quote without printing them, each with a reason (none so far)."""

MAX_FUNCTION_LINES = 4
"""A chapter may define a helper of a few lines; experiment logic belongs in the package."""

MAX_CODE_LINES = 150
"""Code lines (neither blank nor a comment) a chapter may hold in all; the rest belongs in the package."""

OVER_CODE_LINES: dict[str, str] = {
    "06-rbf-estimation.ipynb": "its logic is being moved into the package",
    "07-paper-experiments.ipynb": "its logic is being moved into the package",
}
"""Chapter file -> why it still holds more than ``MAX_CODE_LINES`` code lines."""


def _nb(path):
    return json.loads(path.read_text(encoding="utf-8"))


def _markdown(nb):
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown"]


def _chapters():
    return [pytest.param(p, id=p.name, marks=[pytest.mark.skip(reason=PENDING[p.name])] if p.name in PENDING else [])
            for p in CHAPTERS]


@pytest.mark.parametrize("path", _chapters())
def test_every_number_in_the_prose_is_printed_by_the_chapter(path):
    missing = unbacked(_nb(path), given=GIVEN.get(path.name, ()))
    assert not missing, "prose quotes numbers no output prints: " + "; ".join(
        f"{q.text!r} in {q.sentence[:80]!r}" for q in missing)


@pytest.mark.parametrize("path", _chapters())
def test_sentences_comparing_two_numbers_agree_with_them(path):
    """"A is larger than B", "falls from A to B", "the budget is met": true of the numbers as quoted
    (which the test above finds printed)."""
    wrong = contradictions(_nb(path))
    assert not wrong, "comparisons the numbers contradict: " + "; ".join(
        f"{c.kind}: {c.first.text!r} vs {c.second.text!r} in {c.sentence[:80]!r}" for c in wrong)


@pytest.mark.parametrize("path", _chapters())
def test_segments_are_numbered_from_one(path):
    assert numbering_problems(_nb(path)) == []


@pytest.mark.parametrize("path", _chapters())
def test_the_first_cell_says_what_the_chapter_needs(path):
    first = _markdown(_nb(path))[0]
    assert re.search(r"\*\*Needs:\*\*", first), "the first cell must have a '**Needs:**' paragraph"


@pytest.mark.parametrize("path", _chapters())
def test_the_summary_is_printed_by_a_code_cell(path):
    cells = _nb(path)["cells"]
    heads = [i for i, c in enumerate(cells) if c["cell_type"] == "markdown"
             and re.match(r"\s*##\s+Summary", "".join(c["source"]))]
    assert heads, "no '## Summary' section"
    after = cells[heads[0] + 1]
    assert after["cell_type"] == "code" and after.get("outputs"), "the Summary must start with a printing code cell"


def _chapter_module(path):
    return "chapter" + NOTEBOOK_PATTERN.match(path.name).group(1)


@pytest.mark.parametrize("path", _chapters())
def test_the_chapter_ends_with_exercises_whose_solutions_exist(path):
    cells = _nb(path)["cells"]
    last = "".join(cells[-1]["source"])
    assert cells[-1]["cell_type"] == "markdown" and re.match(r"\s*##\s+Exercises", last), "end with '## Exercises'"
    numbers = [int(n) for n in re.findall(r"\*\*Exercise (\d)", last)]
    assert numbers == list(range(1, len(numbers) + 1)) and 2 <= len(numbers) <= 3
    assert len(re.findall(r"\*\*Exercise \d \(stretch\)", last)) == 1, "one stretch exercise"
    assert len(re.findall(r"\(predict, then run\)", last)) == len(numbers) - 1
    module = importlib.import_module(f"workbook.solutions.{_chapter_module(path)}")
    for n in numbers:
        assert f"solutions.{_chapter_module(path)}.exercise_{n}()" in last
        assert callable(getattr(module, f"exercise_{n}"))


@pytest.mark.parametrize("path", _chapters())
def test_no_chapter_defines_a_long_function(path):
    for i, cell in enumerate(_nb(path)["cells"]):
        if cell["cell_type"] == "code":
            assert long_functions("".join(cell["source"]), MAX_FUNCTION_LINES) == [], f"cell {i}"


def _code_lines(nb) -> int:
    return sum(1 for c in nb["cells"] if c["cell_type"] == "code" for line in "".join(c["source"]).splitlines()
               if line.strip() and not line.lstrip().startswith("#"))


@pytest.mark.parametrize("path", _chapters())
def test_chapters_are_thin(path):
    n = _code_lines(_nb(path))
    if path.name in OVER_CODE_LINES:
        assert n > MAX_CODE_LINES, f"{path.name} is thin now ({n} code lines): take it out of OVER_CODE_LINES"
    else:
        assert n <= MAX_CODE_LINES, f"{n} code lines, at most {MAX_CODE_LINES}: move logic into the package"


def _default_estimators(code: str) -> list[str]:
    """Calls that build the package's default estimator: ``ConfigurationEstimator(...)`` and a
    ``StereoPipeline(...)`` without ``estimator=`` (the default may change; the paper's is asked for by name)."""
    code = "\n".join(line for line in code.splitlines() if not line.lstrip().startswith(("%", "!")))
    found = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Call):
            name = node.func.id if isinstance(node.func, ast.Name) else getattr(node.func, "attr", "")
            if name == "ConfigurationEstimator" or (
                    name == "StereoPipeline" and not any(k.arg == "estimator" for k in node.keywords)):
                found.append(f"{name}(...) at line {node.lineno}")
    return found


_NEGATIVE_ZERO = re.compile(r"(?<![\d.])-0\.0+(?!\d)")
_BINARY_UNITS = re.compile(r"\b(KiB|MiB|GiB|TiB)\b")
_ONE_PLURAL = re.compile(r"(?<![\d.,])1 (permutations|frames|trials|views|segments|samples|bins|entries|steps)\b")


@pytest.mark.parametrize("path", _chapters())
def test_printed_numbers_read_well(path):
    """No "-0.0", one unit family for sizes (decimal: kB, MB, GB, TB, as psutil's memory is printed), no "1 frames"."""
    nb = _nb(path)
    lines = [line for line, _ in output_lines(nb)] + _markdown(nb)
    assert [x for x in lines if _NEGATIVE_ZERO.search(x)] == [], "a negative zero is printed"
    assert [x for x in lines if _BINARY_UNITS.search(x)] == [], "sizes in binary units: use decimal ones"
    assert [x for x in lines if _ONE_PLURAL.search(x)] == [], "'1 <plural>'"


def test_the_readability_checks_find_what_they_look_for():
    assert _NEGATIVE_ZERO.search("<td>-0.0, -1.1</td>") and not _NEGATIVE_ZERO.search("-0.05 and -10.0 and +0.0")
    assert _BINARY_UNITS.search("3.5 MiB") and not _BINARY_UNITS.search("3.5 MB")
    assert _ONE_PLURAL.search("600 frames, 1 permutations") and not _ONE_PLURAL.search("21 permutations, 0.1 frames")


def test_default_estimators_are_found_and_named_ones_are_not():
    code = ("%matplotlib inline\na = ConfigurationEstimator()\nb = ConfigurationEstimator.paper(n_components=5)\n"
            "c = pipeline.StereoPipeline(n_clusters=4)\nd = StereoPipeline(estimator=b)\n"
            "e = StereoPipeline.from_fitted(s, b)\n")
    assert _default_estimators(code) == ["ConfigurationEstimator(...) at line 1", "StereoPipeline(...) at line 3"]


@pytest.mark.parametrize("path", _chapters())
def test_the_papers_method_is_asked_for_by_name(path):
    code = "\n".join("".join(c["source"]) for c in _nb(path)["cells"] if c["cell_type"] == "code")
    assert _default_estimators(code) == [], "ConfigurationEstimator.paper(...): the default may change"


@pytest.mark.parametrize("name", [f"chapter{n}" for n in ("00", "01", "02", "02b", "03", "04", "05", "06", "07")])
def test_the_solutions_ask_for_the_papers_method_by_name(name):
    source = (REPO_ROOT / "notebooks" / "workbook" / "solutions" / f"{name}.py").read_text(encoding="utf-8")
    assert _default_estimators(source) == []


def test_the_speed_chapter_and_its_benchmark_time_frames_with_the_same_function():
    chapter = "\n".join("".join(c["source"]) for c in _nb(REPO_ROOT / "notebooks" / "06-rbf-estimation.ipynb")["cells"]
                         if c["cell_type"] == "code")
    bench = (REPO_ROOT / "benchmarks" / "bench_estimation.py").read_text(encoding="utf-8")
    assert "timing.per_item_time(" in chapter and "timing.per_item_time(" in bench
    assert "def per_frame" not in bench, "bench_estimation times frames with its own loop"


@pytest.mark.parametrize("path", _chapters())
def test_explorers_show_a_figure_in_a_static_view_and_no_widget_state_is_stale(path):
    nb = _nb(path)
    for cell in nb["cells"]:
        for out in cell.get("outputs", []):
            if WIDGET_VIEW in out.get("data", {}):
                assert "image/png" in out["data"], "a widget output needs its first frame as image/png"
    assert stale_widget_models(nb) == set(), "run `python -m workbook.notebook_hygiene` on it (make notebooks does)"


def test_stale_widget_state_is_found_and_stripped_and_shown_widgets_are_kept():
    state = {"view": {"state": {"children": ["IPY_MODEL_child"]}}, "child": {"state": {}},
             "tqdm-bar": {"model_name": "FloatProgressModel", "state": {}}}
    nb = {"cells": [{"cell_type": "code", "outputs": [{"data": {WIDGET_VIEW: {"model_id": "view"}}}]}],
          "metadata": {"widgets": {"application/vnd.jupyter.widget-state+json": {"state": state}}}}
    assert shown_widget_models(nb) == {"view", "child"} and stale_widget_models(nb) == {"tqdm-bar"}
    assert strip_stale_widgets(nb) == 1 and sorted(state) == ["child", "view"]
    nb["cells"] = []
    assert strip_stale_widgets(nb) == 2 and "widgets" not in nb["metadata"]


def test_long_functions_are_found_in_cells_with_magics():
    src = "%matplotlib inline\ndef f(x):\n    y = x\n    z = y\n    w = z\n    return w\ng = lambda x: x\n"
    assert long_functions(src, 4) == [("f", 5)]


def test_the_checks_see_every_chapter():
    assert {p.name for p in CHAPTERS} >= {"00-overview.ipynb", "07-paper-experiments.ipynb"}
