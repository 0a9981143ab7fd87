"""The layer rules, read from the source: who may import whom, and no import cycles."""

import ast
from collections import defaultdict
from pathlib import Path

import pytest

import dualarm

PACKAGE = Path(dualarm.__file__).parent

# Optional dependencies may be imported where they are used (with an install hint).
# fcntl is POSIX-only (the sweep store's lock).
OPTIONAL = (
    "dask",
    "distributed",
    "imageio",
    "imageio_ffmpeg",
    "selenium",
    "optuna",
    "gymnasium",
    "rosbags",
    "yaml",
    "ruckig",
    "mujoco.egl",
    "fcntl",
)


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        yield name, ast.parse(path.read_text(), filename=str(path))


def _imports(tree, module):
    """(imported dualarm module, at module level?, under TYPE_CHECKING?) of every import."""
    package = module if module.count(".") == 0 else module.rsplit(".", 1)[0]
    out = []

    def visit(node, top, typing_only):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for grand in child.body:
                    visit_one(grand, top, True)
                for grand in child.orelse:
                    visit_one(grand, top, typing_only)
                continue
            visit_one(child, top, typing_only)

    def visit_one(child, top, typing_only):
        if isinstance(child, ast.Import):
            for alias in child.names:
                out.append((alias.name, top, typing_only))
        elif isinstance(child, ast.ImportFrom):
            base = child.module or ""
            if child.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - child.level + 1])
                base = f"{base}.{child.module}" if child.module else base
            out.append((base, top, typing_only))
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            visit(child, False, typing_only)
        else:
            visit(child, top, typing_only)

    visit(tree, True, False)
    return out


MODULES = dict(_modules())
IMPORTS = {name: _imports(tree, name) for name, tree in MODULES.items()}


def _layer(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_no_function_level_imports_except_optional_dependencies():
    bad = []
    for module, imports in IMPORTS.items():
        for target, top, _ in imports:
            if not top and not target.startswith(OPTIONAL):
                bad.append(f"{module} imports {target} inside a function")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    ("layer", "forbidden"),
    [
        ("sim", ("tasks", "scenario", "metrics", "experiments", "run", "report", "cli", "bench")),
        ("control", ("sim", "tasks", "scenario", "run", "experiments", "report", "cli", "bench")),
        ("planning", ("control", "sim", "tasks", "run", "experiments", "report", "cli")),
        ("metrics", ("tasks", "run", "experiments", "report", "cli", "control", "planning")),
        ("robot", ("dynamics", "control", "sim", "tasks", "planning", "run", "experiments")),
        ("fuzzy", ("control", "sim", "tasks", "run", "experiments")),
        ("tasks", ("run", "scenario", "experiments", "report", "cli", "bench")),
        # the trial engine runs trials of any experiment; the experiments run on it; tuning
        # tunes the experiments' variants; reproduce composes the experiments and tuning
        ("trials", ("experiments", "tuning", "reproduce", "report", "cli", "bench", "envs")),
        ("experiments", ("tuning", "reproduce", "cli", "bench", "envs")),
        ("tuning", ("reproduce", "cli", "bench", "envs")),
        ("reproduce", ("cli", "bench")),
        # configuration is the file machinery: each layer owns and validates its own section
        (
            "config",
            (
                "tasks",
                "control",
                "sim",
                "scenario",
                "run",
                "experiments",
                "report",
                "cli",
                "bench",
                "envs",
                "dynamics",
                "planning",
                "fuzzy",
                "metrics",
            ),
        ),
    ],
)
def test_layers_import_downward_only(layer, forbidden):
    bad = []
    for module, imports in IMPORTS.items():
        if _layer(module) != layer:
            continue
        for target, _, _ in imports:
            if target.startswith("dualarm.") and _layer(target) in forbidden:
                bad.append(f"{module} imports {target}")
    assert not bad, "\n".join(bad)


def test_metrics_reads_only_the_result_type():
    targets = {t for t, _, _ in IMPORTS["dualarm.metrics"] if t.startswith("dualarm")}
    assert targets <= {"dualarm.sim.result", "dualarm.errors"}, targets


def _first_cycle(graph):
    """A cycle of the directed graph ``{node: successors}`` as a path, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_cycles_between_packages():
    graph = defaultdict(set)
    for module, imports in IMPORTS.items():
        src = _layer(module)
        for target, _, _ in imports:
            if target.startswith("dualarm.") and _layer(target) not in ("", src):
                graph[src].add(_layer(target))
    cycle = _first_cycle(graph)
    assert cycle is None, "package import cycle: " + " -> ".join(cycle)


def _resolve(target):
    """The module an import names: ``from pkg import sub`` is ``pkg.sub`` where that is one."""
    while target and target not in MODULES:
        target = target.rsplit(".", 1)[0] if "." in target else ""
    return target


def _file_graph():
    """Module -> the modules it imports, every import counted (TYPE_CHECKING ones too)."""
    graph = {}
    for module, tree in MODULES.items():
        found = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found.update(_resolve(a.name) for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = next(t for t, _, _ in _imports(ast.Module([node], []), module))
                found.update(_resolve(f"{base}.{a.name}") for a in node.names)
        graph[module] = {m for m in found if m and m != module}
    return graph


def test_no_import_cycles_between_files():
    cycle = _first_cycle(_file_graph())
    assert cycle is None, "file import cycle: " + " -> ".join(cycle)


def test_the_file_cycle_check_finds_a_cycle():
    # the check above must be able to fail: an import back under TYPE_CHECKING is a cycle too
    a = ast.parse("from dualarm.sim import loop")
    b = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import dualarm.x")
    saved = dict(MODULES)
    try:
        MODULES.update({"dualarm.x": a, "dualarm.sim.loop": b})
        assert _first_cycle(_file_graph()) == ["dualarm.sim.loop", "dualarm.x", "dualarm.sim.loop"]
    finally:
        MODULES.clear()
        MODULES.update(saved)


def test_every_public_name_is_importable():
    for module in MODULES:
        if module.endswith("__main__"):
            continue  # running it is running the CLI
        mod = __import__(module, fromlist=["__all__"])
        for name in getattr(mod, "__all__", ()):
            assert hasattr(mod, name), f"{module}.__all__ names {name!r}, which it lacks"
