"""Sphinx extension: one page per registered environment, generated from the code at build time.

Each ``environments/<id>.md`` page shows the task's GIF (``docs/make_images.py``), its class docstring with the
observation, action, Arguments and Levels tables (autodoc), and its committed results: the shipped agent and
the scripted controller on the test episodes (``benchmarks/results/robustness-test``), per level
(``benchmarks/results/levels``), and the shipped agent's learning curve.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []


def _level_agent(task: str, level: int) -> str:
    """The test success of the agent shipped for ``level`` (> 0) of ``task``, or a dash."""
    path = ROOT / "agents" / task / f"level-{level}" / "evaluation.json"
    return f"{json.loads(path.read_text())['success_rate']:.0%}" if path.is_file() else "—"


def _results(task: str) -> list[str]:
    """Markdown lines: the committed success rates of ``task``."""
    lines = []
    test = [r for r in _jsonl(ROOT / "benchmarks/results/robustness-test/results.jsonl") if r.get("task") == task]
    levels = [r for r in _jsonl(ROOT / "benchmarks/results/levels/results.jsonl") if r.get("task") == task]
    if test or levels:
        lines += ["## Results", "", "Success over the test episodes 50 000–50 099, which chose nothing.", ""]
    rate = {r["actor"]: r["success_rate"] for r in test}
    if test and not levels:  # with levels, the level table's row 0 says the same: one table
        lines += ["| level | scripted controller | shipped agent (`--baseline`) |", "|---|---|---|"]
        lines += [f"| 0 | {rate.get('scripted', float('nan')):.0%} | {rate.get('baseline', float('nan')):.0%} |", ""]
    if levels:
        lines += [
            "| level | scripted | scripted, its parameters searched on validation | shipped agent (`--baseline`) |",
            "|---|---|---|---|",
        ]
        for r in levels:
            settings = ", ".join(f"{k}={v:g}" for k, v in r["settings"].items())
            agent = _level_agent(task, r["level"]) if r["level"] else f"{rate.get('baseline', float('nan')):.0%}"
            lines.append(f"| {r['level']} | {r['scripted']:.0%} | {r['tuned']:.0%} ({settings}) | {agent} |")
        lines.append("")
    curve = ROOT / "agents" / task / "learning_curve.png"
    if curve.is_file():
        lines += [
            "The shipped agent's learning curve:",
            "",
            f"![learning curve](../../agents/{task}/learning_curve.png)",
            "",
        ]
        if _cloned(task):
            lines += [
                "The level-0 agent is a clone of the scripted controller's demonstrations (`--demos`), and this is "
                "the curve of its cloning run: its actor learns on a cloning term (alone or beside SAC's), so "
                "return and success need not move together"
                + (
                    " (here the return falls from 100 to −50 while the success holds)."
                    if task == "FingerSlide"
                    else "."
                ),
                "",
            ]
    return lines


def _cloned(task: str) -> bool:
    """Whether the shipped level-0 agent of ``task`` was trained on demonstrations (its command's first line)."""
    command = ROOT / "agents" / task / "command.txt"
    return command.is_file() and "--demos" in command.read_text().splitlines()[0]


def page(env_id: str, first: bool = True) -> str:
    """The Markdown source of the page of ``env_id`` (``first``: the first id of its class, the one whose page
    indexes the class)."""
    spec = gym.spec(env_id)
    module, cls = spec.entry_point.split(":")
    task = cls.removesuffix("Env")
    kwargs = ", ".join(f"{k}={v!r}" for k, v in spec.kwargs.items())
    lines = [
        f"# {env_id}",
        "",
        f"![{task}](../images/{task}.gif)",
        "",
        "```python",
        "import gymnasium as gym",
        "import dlrhit_gym",
        "",
        f'env = gym.make("{env_id}")' + (f"  # registered with {kwargs}" if kwargs else ""),
        "```",
        "",
        f"Episodes of {spec.max_episode_steps} steps. The frames show x_d (orange) on its spring to the fingertip, the "
        "stiffness K_x (blue ellipsoid) and the true (green) and sensed (red) contact forces: "
        '`gym.make(id, render_mode="rgb_array", show_command=True)`.',
        "",
        *_results(task),
        "## Reference",
        "",
        "```{eval-rst}",
        f".. autoclass:: {module}.{cls}",
        *([] if first else ["   :no-index:"]),
        "```",
        "",
    ]
    return "\n".join(lines)


def env_ids() -> list[str]:
    import dlrhit_gym  # noqa: F401  (registers the ids)

    return [k for k in gym.registry if k.startswith("DLRHit/")]


def write_pages(app) -> None:
    out = Path(app.srcdir) / "environments"
    out.mkdir(exist_ok=True)
    names, classes = [], set()
    for env_id in env_ids():
        name, entry = env_id.split("/")[1], gym.spec(env_id).entry_point
        text = page(env_id, entry not in classes)
        classes.add(entry)
        path = out / f"{name}.md"
        if not path.is_file() or path.read_text() != text:  # unchanged pages keep their time: no rebuild
            path.write_text(text)
        names.append(name)
    index = "\n".join(
        [
            "# Environments",
            "",
            "![the tasks](../images/tasks.png)",
            "",
            "```{toctree}",
            ":maxdepth: 1",
            "",
            *names,
            "```",
            "",
        ]
    )
    if not (out / "index.md").is_file() or (out / "index.md").read_text() != index:
        (out / "index.md").write_text(index)


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True}
