"""The modules of snakelab form layers and every import points down.

The import graph is read from the source with ``ast``: every ``import`` and ``from ... import``
of a ``snakelab`` module, at module level and inside functions alike (a function-level import
is still a dependency, only a later one), relative imports resolved. The layer rules read the
modules an import names; the cycle and load checks also count the package a module is in
(importing ``a.b.c`` runs ``a/b/__init__.py`` first). Modules loaded by a computed name
(``importlib.import_module(f"...{name}")``) are not seen.

Checked:

* no import cycle among snakelab's modules;
* every module belongs to one layer of ``LAYERS`` and imports only modules of its own layer
  or of a lower one;
* the studies (``snakelab.experiments``) do not import ``snakelab.plotting``: a study returns
  tidy results and the figures are drawn from them;
* importing ``snakelab.estimation`` loads no rendering, camera or data-set module.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "snakelab"

LAYERS = (
    ("foundations", {"snakelab", "_checks", "_files", "_registry", "rig_drift", "input_checks", "model_selection"}),
    ("storage and the kinematic chain", {"cache", "persistence", "kinematics"}),
    ("robot, cameras, image geometry, scale-out, interpolation",
     {"robot", "camera", "geometry", "engine", "partitioned_rbf", "calibration_files"}),
    ("models and error measures", {"metrics", "physics", "render", "segmentation", "style", "eigen_rbf"}),
    ("image measurements and estimators (no data sets, no rendering)",
     {"descriptors", "shifts", "augmentation", "io", "preprocess", "refinement", "estimator_base", "cascade",
      "paper_estimator", "estimation", "lookup_table"}),
    ("data sets", {"dataset"}),
    ("products of a data set", {"features", "trajectories", "timing"}),
    ("filtering over sequences", {"tracking"}),
    ("images in, angles out", {"pipeline"}),
    ("costs of a fitted pipeline", {"stage_costs"}),
    ("the study model", {"studies"}),
    ("studies", {"experiments", "experiments.*"}),
    ("figures", {"plotting", "plotting.*"}),
    ("the reproduction", {"reproduce"}),
    ("command line", {"__main__"}),
)
"""snakelab's layers, bottom first: module names relative to ``snakelab``; ``pkg.*`` is every
module of a subpackage."""

def _module_files() -> dict[str, tuple[Path, bool]]:
    modules = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        modules[".".join(parts)] = (path, is_package)
    return modules


MODULES = _module_files()


def _resolve(name: str) -> str | None:
    """The snakelab module ``name`` loads: itself, or the module it is an attribute of."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _with_parents(name: str) -> set[str]:
    parts = name.split(".")
    return {".".join(parts[:i]) for i in range(2, len(parts) + 1)}


def imported_modules(name: str, tree: ast.AST, is_package: bool) -> set[str]:
    """The snakelab modules a module's source names in an import, anywhere in it.

    Parameters
    ----------
    name : str
        The module's dotted name, e.g. ``"snakelab.experiments.beyond"``.
    tree : ast.AST
        Its parsed source.
    is_package : bool
        Whether it is a package's ``__init__`` (relative imports start from the package itself).

    Returns
    -------
    set of str
        Dotted names of the snakelab modules imported (``from pkg import name`` counts as
        importing ``pkg.name`` when that is a module), without the module itself and its own
        parent packages.
    """
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            if target.split(".")[0] == "snakelab" and (resolved := _resolve(target)):
                found.add(resolved)
    return found - _with_parents(name) - {"snakelab"}


def _short(name: str) -> str:
    return name.removeprefix("snakelab.") if name != "snakelab" else name


def import_graph(loaded: bool = False) -> dict[str, set[str]]:
    """Every snakelab module and the snakelab modules it imports, names relative to ``snakelab``.

    Parameters
    ----------
    loaded : bool
        False: the modules its imports name. True: every module importing it loads, i.e. also
        the packages those modules are in (their ``__init__`` runs first).

    Returns
    -------
    dict of str to set of str
        Each module and the modules it imports.
    """
    graph = {}
    for name, (path, is_package) in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        found = imported_modules(name, tree, is_package)
        if loaded:
            found = set().union(*(_with_parents(m) for m in found)) - _with_parents(name)
        graph[_short(name)] = {_short(m) for m in found}
    return graph


def layer_of(module: str) -> int:
    """The index in ``LAYERS`` of a module (name relative to ``snakelab``).

    Parameters
    ----------
    module : str
        E.g. ``"render"`` or ``"experiments.beyond"``.

    Returns
    -------
    int
        Its layer, 0 at the bottom.

    Raises
    ------
    KeyError
        The module is in no layer.
    """
    for index, (_, members) in enumerate(LAYERS):
        if module in members or any(m.endswith(".*") and module.startswith(m[:-1]) for m in members):
            return index
    raise KeyError(f"snakelab.{module} is in no layer of LAYERS: add it where its imports put it")


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of a graph: its strongly connected components of more than one module.

    Parameters
    ----------
    graph : dict of str to set of str
        Each module and the modules it imports.

    Returns
    -------
    list of list of str
        Each cycle's modules, sorted; empty when the graph is acyclic.
    """
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):  # Tarjan's algorithm
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in graph.get(node, ()):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _violations(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    edges = set()
    for module, imports in graph.items():
        for target in imports:
            if layer_of(target) > layer_of(module):
                edges.add((module, target))
            if module.split(".")[0] == "experiments" and target.split(".")[0] == "plotting":
                edges.add((module, target))
    return edges


GRAPH = import_graph()
LOADED = import_graph(loaded=True)


def test_the_graph_sees_module_level_function_level_and_relative_imports():
    source = (
        "from .. import kinematics\n"
        "from .common import frame_splitter\n"
        "from ..plotting import stereo\n"
        "import snakelab.render\n"
        "def f():\n"
        "    from snakelab.dataset import make_dataset\n"
        "    import numpy\n"
    )
    found = imported_modules("snakelab.experiments.beyond", ast.parse(source), is_package=False)
    assert found == {"snakelab.kinematics", "snakelab.experiments.common", "snakelab.plotting.stereo",
                     "snakelab.render", "snakelab.dataset"}
    assert "dataset" in GRAPH["trajectories"] and "cascade" in GRAPH["estimation"]
    # importing snakelab.plotting.stereo also runs the package snakelab.plotting: "loaded" sees it
    assert _with_parents("snakelab.plotting.stereo") == {"snakelab.plotting", "snakelab.plotting.stereo"}
    assert all(GRAPH[module] <= LOADED[module] for module in GRAPH)


def test_the_cycle_finder_finds_a_cycle_and_passes_a_chain():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_every_module_is_in_exactly_one_layer():
    for module in GRAPH:
        owners = [name for name, members in LAYERS if module in members
                  or any(m.endswith(".*") and module.startswith(m[:-1]) for m in members)]
        assert len(owners) == 1, f"snakelab.{module} is in layers {owners}"
    listed = {m for _, members in LAYERS for m in members if not m.endswith(".*")}
    assert listed <= set(GRAPH), f"LAYERS names modules that do not exist: {sorted(listed - set(GRAPH))}"


def test_there_is_no_import_cycle():
    assert cycles(LOADED) == []


def test_imports_point_down_the_layers_and_studies_do_not_draw():
    new = sorted(_violations(GRAPH))
    assert not new, "imports that point up a layer (or from a study into plotting): " + ", ".join(
        f"{a} (layer {LAYERS[layer_of(a)][0]!r}) -> {b} (layer {LAYERS[layer_of(b)][0]!r})" for a, b in new)


def test_importing_the_estimators_loads_no_rendering_and_no_data_set_code():
    graph = LOADED
    seen, todo = set(), ["estimation"]
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo.extend(graph[module])
    assert not seen & {"render", "camera", "dataset"}, sorted(seen)
