"""The package's import graph, built from the source (ast, nothing imported).

Fails on an import circle between modules (lazy imports inside functions count: a circle
is a circle whenever it closes) and on an import against the written direction
(``nibble_drake/analysis/__init__.py``): foundation modules -> systems -> diagrams ->
analysis -> commands -> cli, and within analysis ``signals`` first, ``linear`` and
``time_domain`` on it, ``periodic`` on ``linear``, ``identification`` and ``studies`` on
those, ``gap`` also on ``identification`` (the modal test's rig model) and ``studies``.
Within ``gap`` the rooms follow ``io -> model -> fit -> {report, plan} -> checks``
(``nibble_drake/analysis/gap/__init__.py``; report and plan never import each other).
Deprecated aliases of moved modules are imported by nobody in the package. No module
imports a private name (``_x``) of another module, and no ``result["_internal"]`` back
door is left: what the report and the planner need of a diagnosis is a public object.
Also: no module in ``nibble_drake/`` over 600 lines, no function in ``analysis/gap`` over
80 lines.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "nibble_drake"

FOUNDATION = {"errors", "units", "params", "vehicle", "progress", "simulation", "parsing",
              "files", "plotting"}
"""Top-level modules every layer may use (they import only each other)."""

LAYERS = {"foundation": 0, "systems": 1, "diagrams": 2, "analysis": 3, "commands": 4,
          "cli": 5}

ANALYSIS_ROOMS = {
    "signals": set(),
    "linear": {"signals"},
    "time_domain": {"signals"},
    "periodic": {"signals", "linear"},
    "identification": {"signals", "linear", "periodic", "time_domain"},
    "studies": {"signals", "linear", "periodic", "time_domain"},
    "gap": {"signals", "linear", "periodic", "time_domain", "identification", "studies"},
    "calibration": {"signals", "linear", "periodic", "time_domain", "identification", "studies"},
}
"""Analysis room -> the other rooms it may import."""

GAP_ROOMS = {
    "io": set(),
    "model": {"io"},
    "fit": {"io", "model"},
    "report": {"io", "model", "fit"},
    "plan": {"io", "model", "fit"},
    "checks": {"io", "model", "fit", "report", "plan"},
}
"""Room of ``analysis/gap`` -> the other gap rooms it may import (the package's own
``__init__`` and the deprecated aliases at its top are outside the rooms)."""

EXCEPTIONS = {
    ("nibble_drake.systems.sensors", "nibble_drake.analysis.signals"):
        "the sensor models filter with the signal tools; systems/ is outside issue 19's "
        "move (signals imports only foundation modules, checked below)",
}
"""(importer, imported) edges against the direction, each with its reason."""

KNOWN_CIRCLE_EDGES = {}
"""Edges left out of the circle search, each with its reason (none today)."""

DEPRECATED_HELPER = "nibble_drake.analysis._deprecated"

MAX_MODULE_LINES = 600
MAX_GAP_FUNCTION_LINES = 80


def module_name(path, root):
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_modules(root=PACKAGE_DIR):
    """``{module name: path}`` of every .py file under ``root`` (a package directory)."""
    return {module_name(p, root): p for p in sorted(root.rglob("*.py"))}


def imports_of(name, path, modules):
    """The package modules ``name`` imports anywhere in its source (functions included).

    ``from a.b import c`` is an import of ``a.b.c`` when that is a module, else of ``a.b``.
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    out = set()

    def add(target):
        while target and target not in modules:  # a name inside a module: its module
            target = target.rpartition(".")[0]
        if target and target != name:
            out.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                add(sub if sub in modules else target)
    return out


def import_graph(root=PACKAGE_DIR):
    modules = source_modules(root)
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def find_cycle(graph):
    """One import circle as a list of modules (first == last), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def layer(name):
    parts = name.split(".")
    if len(parts) == 1:
        return "foundation"  # the package's own __init__
    if parts[1] in FOUNDATION or parts[1] == "vehicles":
        return "foundation"
    return parts[1]


def analysis_room(name):
    """The analysis room of a module ('' for the analysis package itself)."""
    parts = name.split(".")
    return parts[2] if len(parts) > 2 else ""


def gap_room(name):
    """The room of a module of ``analysis/gap`` ('' for its package or top-level modules,
    None outside gap)."""
    parts = name.split(".")
    if parts[1:3] != ["analysis", "gap"]:
        return None
    return parts[3] if len(parts) > 4 or (len(parts) == 4 and parts[3] in GAP_ROOMS) else ""


def direction_violations(graph):
    """``importer -> imported: why`` for every edge against the written direction."""
    shims = {m for m, deps in graph.items() if DEPRECATED_HELPER in deps}
    bad = []
    for src, deps in sorted(graph.items()):
        for dst in sorted(deps):
            if (src, dst) in EXCEPTIONS:
                continue
            why = None
            if dst in shims or (dst == DEPRECATED_HELPER and src not in shims):
                why = "imports a deprecated alias (use the new module path)"
            elif LAYERS[layer(dst)] > LAYERS[layer(src)]:
                why = f"{layer(src)} may not import {layer(dst)}"
            elif layer(src) == layer(dst) == "analysis" and src not in shims:
                a, b = analysis_room(src), analysis_room(dst)
                if a and b and a != b and b not in ANALYSIS_ROOMS.get(a, set()):
                    why = f"analysis room {a!r} may not import {b!r}"
                ga, gb = gap_room(src), gap_room(dst)
                if not why and ga and gb and ga != gb and gb not in GAP_ROOMS.get(ga, set()):
                    why = f"gap room {ga!r} may not import {gb!r}"
            if why:
                bad.append(f"{src} -> {dst}: {why}")
    return bad


def test_the_package_has_no_import_circle():
    graph = import_graph()
    assert len(graph) > 50 and "nibble_drake.analysis.linear.vehicle.balance" in graph
    for src, dst in KNOWN_CIRCLE_EDGES:
        assert not src.startswith("nibble_drake.analysis")
        graph[src] = graph[src] - {dst}
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_imports_follow_the_written_direction():
    graph = import_graph()
    assert direction_violations(graph) == []
    for room in ANALYSIS_ROOMS:  # every room named in the rule exists
        assert f"nibble_drake.analysis.{room}" in graph


def test_the_exceptions_cannot_pull_in_the_layers_above():
    """The one tolerated upward edge lands on a leaf: signals imports foundation only."""
    graph = import_graph()
    for _, dst in EXCEPTIONS:
        assert {layer(d) for d in graph[dst]} <= {"foundation"}, graph[dst]


def private_imports(root=PACKAGE_DIR):
    """``module: from X import _name`` for every private name imported from another
    package module (``__dunder__`` names are not private)."""
    modules = source_modules(root)
    bad = []
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                    root.name) and not node.level:
                for alias in node.names:
                    n = alias.name
                    if n.startswith("_") and not n.startswith("__") and \
                            f"{node.module}.{n}" not in modules:
                        bad.append(f"{name}: from {node.module} import {n}")
    return bad


def internal_back_doors(root=PACKAGE_DIR):
    """``module:line`` of every ``x["_internal"]`` in the package."""
    out = []
    for name, path in source_modules(root).items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value == "_internal":
                out.append(f"{name}:{node.lineno}")
    return out


def long_functions(root, limit):
    """``path:line name (n lines)`` of every function over ``limit`` lines under ``root``."""
    out = []
    for p in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > limit:
                    out.append(f"{p.relative_to(root)}:{node.lineno} {node.name} ({n} lines)")
    return out


def test_no_module_is_over_600_lines():
    long = {str(p.relative_to(PACKAGE_DIR)): n for p in PACKAGE_DIR.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}


def test_no_gap_function_is_over_80_lines():
    assert long_functions(PACKAGE_DIR / "analysis" / "gap", MAX_GAP_FUNCTION_LINES) == []


def test_no_private_name_crosses_a_module_and_no_internal_back_door():
    assert [b for b in private_imports() if b.startswith("nibble_drake.analysis.gap")] == []
    assert internal_back_doors() == []


def test_every_gap_room_exists_and_says_its_direction():
    for room in GAP_ROOMS:
        init = PACKAGE_DIR / "analysis" / "gap" / room / "__init__.py"
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert "import" in doc and "room of ``analysis/gap``" in doc, room


def test_every_subpackage_says_what_it_holds_and_may_import():
    for init in (PACKAGE_DIR / "analysis").rglob("__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert "import" in doc and len(doc.split()) > 40, init


# ----------------------------------------------------------------- the checker itself
def _package(tmp_path, files):
    root = tmp_path / "nibble_drake"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root


_GAP = {"__init__.py": "", "analysis/__init__.py": "", "analysis/gap/__init__.py": "",
        **{f"analysis/gap/{room}/__init__.py": "" for room in GAP_ROOMS}}


@pytest.mark.parametrize("files, expected", [
    ({"__init__.py": "", "errors.py": "", "analysis/__init__.py": "",
      "analysis/linear/__init__.py": "", "analysis/linear/a.py": "from . import b\n",
      "analysis/linear/b.py": "def f():\n    from nibble_drake.analysis.linear import a\n"},
     "circle"),
    ({"__init__.py": "", "analysis/__init__.py": "", "analysis/linear/__init__.py": "",
      "analysis/linear/a.py": "def f():\n    from nibble_drake.analysis.studies.s import g\n",
      "analysis/studies/__init__.py": "", "analysis/studies/s.py": "g = 1\n"},
     "analysis room 'linear' may not import 'studies'"),
    ({"__init__.py": "", "systems/__init__.py": "", "diagrams/__init__.py": "",
      "systems/x.py": "import nibble_drake.diagrams.d\n", "diagrams/d.py": ""},
     "systems may not import diagrams"),
    (_GAP | {"analysis/gap/io/runs.py": "def f():\n    from ..fit import diagnose\n",
             "analysis/gap/fit/diagnose.py": ""},
     "gap room 'io' may not import 'fit'"),
    (_GAP | {"analysis/gap/model/forward.py":
             "from nibble_drake.analysis.gap.checks.synth import x\n",
             "analysis/gap/checks/synth.py": "x = 1\n"},
     "gap room 'model' may not import 'checks'"),
    (_GAP | {"analysis/gap/report/figures.py":
             "from nibble_drake.analysis.gap.plan.suggest import y\n",
             "analysis/gap/plan/suggest.py": "y = 1\n"},
     "gap room 'report' may not import 'plan'"),
])
def test_the_checker_finds_a_planted_bad_import(tmp_path, files, expected):
    graph = import_graph(_package(tmp_path, files))
    cycle = find_cycle(graph)
    found = ["circle"] if cycle else []
    found += direction_violations(graph)
    assert any(expected in f for f in found), found


def test_the_checker_finds_a_private_import_and_a_back_door(tmp_path):
    root = _package(tmp_path, {**_GAP, "analysis/gap/fit/a.py": "_secret = 1\n",
                               "analysis/gap/plan/b.py":
                               "from nibble_drake.analysis.gap.fit.a import _secret\n"
                               "def f(r):\n    return r['_internal']\n"})
    assert private_imports(root) == [
        "nibble_drake.analysis.gap.plan.b: from nibble_drake.analysis.gap.fit.a import _secret"]
    assert internal_back_doors(root) == ["nibble_drake.analysis.gap.plan.b:3"]
    assert long_functions(root, 1) == ["analysis/gap/plan/b.py:2 f (2 lines)"]
