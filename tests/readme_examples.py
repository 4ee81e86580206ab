"""The code shown in the project's READMEs, extracted so that it can be run: the Python blocks by
``tests/test_readme.py`` and by CI's core-only check (``.ci/core_check.py``, without pytest), the
Quickstart's shell lines by ``.ci/run``."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
READMES = ("README.md", "agents/README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")))
_FENCE = re.compile(r"^```(\w*)\s*$")


def code_blocks(readme: str, language: str) -> list[tuple[int, str]]:
    """(first line number, text) of every fenced ``language`` block of ``readme`` (relative to the root)."""
    blocks, current, start, lang = [], None, 0, ""
    for number, line in enumerate((ROOT / readme).read_text().splitlines(), 1):
        fence = _FENCE.match(line)
        if fence and current is None:
            current, start, lang = [], number + 1, fence.group(1)
        elif line.strip() == "```" and current is not None:
            if lang == language:
                blocks.append((start, "\n".join(current) + "\n"))
            current = None
        elif current is not None:
            current.append(line)
    return blocks


def python_examples() -> list[tuple[str, int, str]]:
    """(readme, line, code) of every Python block of :data:`READMES`."""
    return [(r, line, code) for r in READMES for line, code in code_blocks(r, "python")]


def section_commands(heading: str) -> list[str]:
    """The shell lines of the first bash block after the README's ``## heading`` (comments dropped)."""
    lines = (ROOT / "README.md").read_text().splitlines()
    start = lines.index(f"## {heading}") + 1
    for line, code in code_blocks("README.md", "bash"):
        if line > start:
            return [
                c.split("  # ")[0].strip() for c in code.splitlines() if c.strip() and not c.lstrip().startswith("#")
            ]
    raise ValueError(f"README.md has no bash block in its {heading} section")


def quickstart_commands() -> list[str]:
    """The shell lines of the README's Quickstart block (the first bash block after its heading)."""
    return section_commands("Quickstart")


if __name__ == "__main__":  # .ci/run: print Quickstart line N (1-based), or the docs command ("docs")
    import sys

    print(
        section_commands("Documentation")[0] if sys.argv[1] == "docs" else quickstart_commands()[int(sys.argv[1]) - 1]
    )
