"""The layout (README "Layout", DESIGN section 7): one folder a stage, in floors, no circles.

Read from the code's own imports (every ``import`` and ``from ... import``, at module level or
inside functions), not from what happens to be loaded: a lower floor never imports an upper
one, and no module imports another in a circle.
"""

import ast
import os

import networkx as nx

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: package -> floor; a package may import its own floor's others only where listed below
FLOORS = {"reasoning": 0, "bathymetry": 0, "gozone_prolog": 0,
          "vehicles": 1, "petri": 1, "discover": 1,
          "gozone_runtime": 2, "campaign": 3, "cli": 4}
#: imports across packages of the same floor that the layering allows
SIDEWAYS = {("discover", "vehicles")}
FOLDER = {"gozone_prolog": "prolog"}


def _modules():
    mods = {}
    for pkg in FLOORS:
        base = os.path.join(ROOT, FOLDER.get(pkg, pkg))
        for dirpath, _, files in os.walk(base):
            for f in files:
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(dirpath, f), base)[:-3].replace(os.sep, ".")
                    name = pkg if rel == "__init__" else pkg + "." + rel.removesuffix(".__init__")
                    mods[name] = os.path.join(dirpath, f)
    return mods


def _imports(mods):
    graph = nx.DiGraph()
    for name, path in mods.items():
        graph.add_node(name)
        package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), path)
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = package.split(".")
                    parts = parts[:len(parts) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in mods]
                targets = subs or [base]
            for t in targets:
                while t and t not in mods:  # `import a.b.c` of a module: its nearest module
                    t = t.rpartition(".")[0]
                if t and t != name:
                    graph.add_edge(name, t)
    return graph


def test_no_module_imports_another_in_a_circle():
    graph = _imports(_modules())
    assert graph.number_of_nodes() > 60  # the whole tree was read
    cycles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert cycles == []


def test_no_floor_imports_an_upper_one():
    graph = _imports(_modules())
    bad = []
    for a, b in graph.edges:
        pa, pb = a.split(".")[0], b.split(".")[0]
        if pa == pb:
            continue
        if FLOORS[pb] > FLOORS[pa] or (FLOORS[pb] == FLOORS[pa] and (pa, pb) not in SIDEWAYS):
            bad.append(f"{a} -> {b}")
    assert bad == []


def test_command_modules_never_import_the_parser():
    graph = _imports(_modules())
    families = [m for m in graph if m.startswith("cli.") and m not in ("cli.main", "cli.__main__")]
    assert {"cli.mission", "cli.flight", "cli.survey", "cli.campaign", "cli.common"} <= set(families)
    assert [m for m in families if graph.has_edge(m, "cli.main") or graph.has_edge(m, "cli")] == []
