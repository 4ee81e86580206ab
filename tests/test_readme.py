"""The READMEs' examples run as shown: every Python block executes; the Quickstart's shell lines are what
CI runs (``.ci/run`` reads them from README.md, so they cannot drift apart)."""

from __future__ import annotations

import importlib.util
import re
import tomllib

import pytest
from readme_examples import ROOT, python_examples, quickstart_commands

EXAMPLES = python_examples()


def test_the_readmes_have_python_examples():
    assert any(readme == "README.md" for readme, _, _ in EXAMPLES)


@pytest.mark.parametrize(("readme", "line", "code"), EXAMPLES, ids=[f"{r}:{n}" for r, n, _ in EXAMPLES])
def test_python_example_runs(readme, line, code, tmp_path, monkeypatch):
    for module in ("stable_baselines3", "torch"):
        if module in code and importlib.util.find_spec(module) is None:
            pytest.skip(f"{readme}:{line} needs the rl extra")
    monkeypatch.chdir(tmp_path)  # whatever an example writes lands here
    exec(compile(code, f"{readme}:{line}", "exec"), {"__name__": "__readme__"})


def test_quickstart_is_what_ci_runs():
    lines = quickstart_commands()
    assert len(lines) == 2
    assert "pip install ." in lines[0] and "dlrhit-gym reproduce" in lines[0]
    assert "pytest" in lines[1] and "[test,rl]" in lines[1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "quickstart 1" in ci and "quickstart 2" in ci
    assert "--system-site-packages" not in ci


def test_ci_lowest_constraints_are_the_lower_bounds():
    """Each pin of .ci/constraints-lowest.txt is the lower bound that pyproject.toml states."""

    def version(v: str) -> tuple[int, ...]:
        parts = [int(x) for x in v.split(".")]
        return tuple(parts + [0] * (3 - len(parts)))

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(meta["dependencies"]) + [r for extra in meta["optional-dependencies"].values() for r in extra]
    bounds = {}
    for r in reqs:
        m = re.match(r"([A-Za-z0-9_.-]+)(?:\[[^]]*\])?\s*(?:>=|==)\s*([0-9][0-9.]*)", r)  # extras allowed
        if m:
            bounds[m.group(1).lower().replace("_", "-")] = m.group(2)
    pins = {}
    for row in (ROOT / ".ci" / "constraints-lowest.txt").read_text().splitlines():
        if row.strip() and not row.startswith("#"):
            name, pinned = row.split("==")
            pins[name.strip().lower()] = pinned.strip()
    assert pins, "no pins"
    for name, pin in pins.items():
        assert name in bounds, f"{name} is pinned but not a dependency"
        assert version(pin) == version(bounds[name]), f"{name}: pinned {pin}, lower bound {bounds[name]}"
    for core in ("mujoco", "numpy", "numba", "gymnasium", "stable-baselines3"):
        assert core in pins, f"{core}'s lower bound is not tested"
