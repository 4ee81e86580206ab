"""The package's layout: its wings import one way only, from the top down (``cli`` → ``bench`` → ``rl`` →
``envs`` / ``paper`` → ``sim``), no import circle anywhere in ``dlrhit_gym`` (imports inside functions count: they
hide a circle, they do not remove it), no module over 600 lines, and no function of the learning side longer
than 60 lines."""

from __future__ import annotations

import ast
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import dlrhit_gym

PACKAGE = Path(dlrhit_gym.__file__).resolve().parent
RANKS = {
    "shared": 0,  # figures.py, the plotting helper of paper, rl and bench, and fingerprint.py: import nothing of it
    "sim": 1,  # the simulated hand and its 5 kHz controller
    "envs": 2,  # the Gymnasium envs (and episodes)
    "paper": 2,  # the paper's experiments: beside the envs, neither imports the other
    "rl": 3,  # training, evaluation, demonstrations, datasets
    "bench": 4,  # the benchmarks behind `dlrhit-gym bench`
    "cli": 5,  # the command line
    "face": 6,  # dlrhit_gym/__init__.py: `import dlrhit_gym`, `from dlrhit_gym import Hand`
    "compat": 7,  # the deprecated paths of 0.1.0 (nothing of the package may import them)
}
"""A module may import the modules of its own wing and of wings of a lower rank, nothing else."""
SHIMS = {"hand": "sim", "training": "rl", "evaluation": "rl", "tasks": "rl", "normalization": "rl", "episodes": "envs"}
TOP_LEVEL = {
    "": "face",
    "figures": "shared",
    "fingerprint": "shared",
    "cli": "cli",
    "_moved": "compat",
    **dict.fromkeys(SHIMS, "compat"),
}
"""The wing of each module at the top of ``dlrhit_gym/`` (folders are their own wing)."""
LEARNING = ("rl", "envs.episodes", "cli")  # modules (or whole wings) whose functions stay under 60 lines
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 600


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, name: str) -> set[str]:
    """The package's modules that ``path`` (module ``name``) imports, at any depth of its code."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            found |= {f"{mod}.{a.name}" for a in node.names}  # `from . import envs` names a module
    return found


DATA = ("agents", "assets")  # the shipped agents and MJCF files, packages of the wheel (not of an editable install)


def _files() -> dict[str, Path]:
    files = {_module(p): p for p in PACKAGE.rglob("*.py")}
    return {m: p for m, p in files.items() if m.split(".")[1:2] not in ([d] for d in DATA)}


def _graph() -> dict[str, set[str]]:
    files = _files()
    graph = {}
    for name, path in files.items():
        targets = {m for m in _imports(path, name) if m in files and m != name}
        graph[name] = {t for t in targets if not name.startswith(t + ".")}  # a module's own package: its parent
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_in_the_package():
    graph = _graph()
    assert {"dlrhit_gym.rl.training", "dlrhit_gym.rl.evaluation", "dlrhit_gym.sim.hand"} <= set(graph)
    assert "dlrhit_gym.rl.tasks" in graph["dlrhit_gym.rl.evaluation"]  # the graph sees function-level imports too
    assert _cycles(graph) == []


def _wing(module: str) -> str:
    """The wing of ``module`` (a dotted name in the package): its folder, or :data:`TOP_LEVEL`'s entry."""
    parts = module.split(".")[1:]
    if len(parts) > 1 or (parts and parts[0] in RANKS and parts[0] not in TOP_LEVEL):
        return parts[0]
    return TOP_LEVEL[parts[0] if parts else ""]


def _upward(graph: dict[str, set[str]]) -> list[str]:
    return sorted(
        f"{a} ({_wing(a)}) imports {b} ({_wing(b)})"
        for a, targets in graph.items()
        for b in targets
        if _wing(a) != _wing(b) and RANKS[_wing(b)] >= RANKS[_wing(a)]
    )


def test_the_wing_check_finds_an_upward_import():
    assert _upward({"dlrhit_gym.sim.hand": {"dlrhit_gym.envs.base"}}) == [
        "dlrhit_gym.sim.hand (sim) imports dlrhit_gym.envs.base (envs)"
    ]
    assert _upward({"dlrhit_gym.paper.experiments": {"dlrhit_gym.envs"}})  # siblings do not import each other
    assert _upward({"dlrhit_gym.rl.training": {"dlrhit_gym.training"}})  # nor does anything import a shim
    assert _upward({"dlrhit_gym.rl.training": {"dlrhit_gym.sim.hand", "dlrhit_gym.figures"}}) == []


def test_every_module_has_a_wing_and_no_import_points_up():
    graph = _graph()
    unplaced = [m for m in graph if m.count(".") == 1 and m.split(".")[1] not in RANKS | TOP_LEVEL]
    assert not unplaced, f"assign these top-level modules a wing in TOP_LEVEL: {unplaced}"
    assert {_wing(m) for m in graph} == set(RANKS)
    assert _upward(graph) == []


def test_no_module_over_600_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py") if (n := len(p.read_text().splitlines()))
            > MAX_MODULE_LINES}  # fmt: skip
    assert not long, long


def test_no_learning_function_over_60_lines():
    long = []
    for name, path in _files().items():
        if not any(name == f"dlrhit_gym.{m}" or name.startswith(f"dlrhit_gym.{m}.") for m in LEARNING):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{name}.{node.name}: {n} lines")
    assert "dlrhit_gym.rl.training" in _files()
    assert not long, long


@pytest.mark.parametrize(("old", "wing"), sorted(SHIMS.items()))
def test_an_old_path_is_the_new_module_with_a_deprecation_warning(old, wing):
    if old == "normalization":  # SB3's statistics, subclassed: the rl extra
        pytest.importorskip("stable_baselines3", reason="needs the rl extra")
    code = (
        "import importlib, warnings\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        f"    old = importlib.import_module('dlrhit_gym.{old}')\n"
        f"new = importlib.import_module('dlrhit_gym.{wing}.{old}')\n"
        "assert old is new, (old, new)\n"
        "ours = [x for x in w if 'dlrhit_gym' in str(x.message)]  # not other packages' own warnings\n"
        "assert [x.category for x in ours] == [DeprecationWarning], [str(x.message) for x in w]\n"
        f"assert 'dlrhit_gym.{wing}.{old}' in str(ours[0].message)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_package_imports_no_old_path():
    """``import dlrhit_gym`` and making every env warn of no deprecation: the package imports only new paths."""
    code = (
        "import warnings\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        "import gymnasium as gym, dlrhit_gym, dlrhit_gym.cli\n"
        "from dlrhit_gym.envs import ENV_IDS\n"
        "for i in ENV_IDS:\n"
        "    gym.make(i).close()\n"
        "import sys\n"
        f"assert not {{'dlrhit_gym.' + m for m in {sorted(SHIMS)!r}}} & set(sys.modules), 'a shim was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_version_is_the_installed_one():
    from importlib.metadata import version

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert dlrhit_gym.__version__ == version("dlrhit-gym")
