"""The import graph, read from the source with ``ast``: data flows one way.

- no module cycles (imports inside functions and ``if TYPE_CHECKING:`` blocks count too);
- hrl_mujoco's layers in one order, each importing only itself and those below it:
  base < sim < envs < agent < studies < cli, with the package's own ``__init__`` (the env
  registration) just below cli;
- the repository's folders in one direction: hrl_mujoco's modules may import eval/,
  controllers/ and mjcf_scenes/, and those three import nothing of the project but themselves;
- nothing imports the command line.
"""


import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Repository folder -> the package it installs as (pyproject.toml's package-dir).
FOLDERS = {"hrl_mujoco": "hrl_mujoco", "eval": "hrl_mujoco.eval",
           "controllers": "hrl_mujoco.controllers", "mjcf_scenes": "hrl_mujoco.mjcf_scenes"}
LEAVES = ("hrl_mujoco.eval", "hrl_mujoco.controllers", "hrl_mujoco.mjcf_scenes")
# hrl_mujoco's layers, lowest first; a module may import its own layer and those below.
LAYERS = ("base", "sim", "envs", "agent", "studies", "", "cli")  # "": hrl_mujoco/__init__.py


def module_files() -> dict[str, Path]:
    out = {}
    for folder, package in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for target in targets:
            # The longest known module the target names (a module, or a name inside one).
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def graph() -> dict[str, set[str]]:
    files = module_files()
    known = set(files)
    return {name: imports_of(name, path, known) for name, path in files.items()}


def test_the_graph_reads_real_edges():
    g = graph()
    assert "hrl_mujoco.sim.physics" in g["hrl_mujoco.envs.lane_change"]
    assert "hrl_mujoco.controllers.pid" in g["hrl_mujoco.controllers.tracking"]  # relative
    assert "hrl_mujoco.envs.rendering" in g["hrl_mujoco.envs.lane_change"]  # an import inside a function


def test_no_module_cycles():
    g = graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(g):
        if v not in index:
            visit(v)
    assert cycles == []


def test_eval_controllers_and_scenes_import_nothing_of_the_rest():
    for name, targets in graph().items():
        leaf = next((p for p in LEAVES if name == p or name.startswith(p + ".")), None)
        if leaf is None:
            continue
        outside = [t for t in targets if not (t == leaf or t.startswith(leaf + "."))]
        assert outside == [], f"{name} imports {outside}"


def layer(name: str) -> int | None:
    """The rank of a module of hrl_mujoco's own layers (None for the leaf folders)."""
    if any(name == p or name.startswith(p + ".") for p in LEAVES):
        return None
    parts = name.split(".")
    sub = parts[1] if len(parts) > 1 else ""
    assert sub in LAYERS, f"{name} is in no layer: put it in one of {LAYERS}"
    return LAYERS.index(sub)


def test_every_import_runs_down_the_layers():
    upward = []
    for name, targets in graph().items():
        mine = layer(name)
        if mine is None:
            continue
        for target in targets:
            theirs = layer(target)
            if theirs is not None and theirs > mine:
                upward.append(f"{name} -> {target}")
    assert upward == []


def test_the_layer_check_sees_an_upward_import():
    assert layer("hrl_mujoco.sim.physics") < layer("hrl_mujoco.envs.config") < layer(
        "hrl_mujoco.agent.training") < layer("hrl_mujoco.studies.table") < layer(
        "hrl_mujoco") < layer("hrl_mujoco.cli.main")


def test_nothing_imports_the_command_line():
    importers = [name for name, targets in graph().items()
                 if any(t.startswith("hrl_mujoco.cli") for t in targets)
                 and not name.startswith("hrl_mujoco.cli")]
    assert importers == []


# A file past this many lines has been found to hold more than one concern: split it where the
# concerns part, not in halves.
MAX_LINES = 600


def test_no_source_file_is_over_the_line_limit():
    long = {str(path.relative_to(ROOT)): n for path in module_files().values()
            if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, f"over {MAX_LINES} lines: {long}"
