"""The docs: every picture the README and the docs pages show exists, every environment has its picture, the
README's results are the committed ones; and, on a built site (``DOCS_HTML`` = its folder, as CI builds it),
every local link and image of every page resolves and headless Chromium shows the pages with their images."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

from dlrhit_gym.rl.tasks import TASKS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", ROOT / "agents" / "README.md", *sorted(DOCS.glob("*.md"))]
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")


def test_every_image_the_readme_and_the_docs_show_exists():
    shown = [(page, target) for page in PAGES for target in IMAGE.findall(page.read_text())]
    assert len(shown) >= 10
    missing = [f"{p.relative_to(ROOT)}: {t}" for p, t in shown if not (p.parent / t).is_file()]
    assert not missing


def test_every_registered_environment_has_its_pictures():
    import gymnasium as gym

    import dlrhit_gym  # noqa: F401

    ids = [k for k in gym.registry if k.startswith("DLRHit/")]
    assert len(ids) >= 6
    for env_id in ids:
        task = gym.spec(env_id).entry_point.split(":")[1].removesuffix("Env")
        for name in (f"{task}.gif", f"{task}.png", f"{task}-thumb.png"):
            assert (DOCS / "images" / name).stat().st_size > 2000, (env_id, name)


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_readme_baseline_table_is_the_committed_results():
    test = {
        (r["task"], r["actor"]): r["success_rate"]
        for r in _jsonl(ROOT / "benchmarks/results/robustness-test/results.jsonl")
    }
    levels = {r["task"]: r for r in _jsonl(ROOT / "benchmarks/results/levels/results.jsonl") if r["level"] == 2}
    readme = (ROOT / "README.md").read_text()
    for task in TASKS:
        row = re.search(rf"^\| {task} \| (\d+) % \| (\S+)(?: %)? \| (\S+)(?: %)? \| (\S+)(?: %)? \|$", readme, re.M)
        assert row, task
        assert int(row[1]) == round(100 * test[(task, "scripted")])
        shipped = test.get((task, "baseline"))
        assert row[2] == ("—" if shipped is None else str(round(100 * shipped))), task
        if task in levels:
            assert int(row[3]) == round(100 * levels[task]["scripted"]) and int(row[4]) == round(
                100 * levels[task]["tuned"]
            )
        else:
            assert row[3] == row[4] == "—"


# ------------------------------------------------------------------ a built site (CI: DOCS_HTML=docs/_build/html)
HTML = Path(os.environ["DOCS_HTML"]).resolve() if os.environ.get("DOCS_HTML") else None
built = pytest.mark.skipif(HTML is None or not (HTML / "index.html").is_file(), reason="no built docs (DOCS_HTML)")


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("href", "src"):
            if tag in ("a", "img", "link", "script") and a.get(key):
                self.links.append(a[key])


@built
def test_every_local_link_and_image_of_the_built_site_resolves():
    pages = sorted(HTML.rglob("*.html"))
    envs = [p for p in pages if p.parent.name == "environments" and p.name != "index.html"]
    assert len(envs) >= 6
    broken = []
    for page in pages:
        parser = _Links()
        parser.feed(page.read_text())
        for link in parser.links:
            url = urlparse(link)
            if url.scheme or link.startswith(("#", "mailto:")) or not url.path:
                continue
            if not (page.parent / unquote(url.path)).resolve().exists():
                broken.append(f"{page.relative_to(HTML)} → {link}")
    assert not broken


def _chromium() -> str | None:
    return next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


def _screenshot(url: str, out: Path) -> np.ndarray:
    from PIL import Image

    subprocess.run(
        [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1200,1400",
         "--virtual-time-budget=5000", f"--screenshot={out}", url],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    return np.asarray(Image.open(out).convert("RGB"), int)


@built
@pytest.mark.skipif(_chromium() is None and not os.environ.get("DOCS_REQUIRE_BROWSER"), reason="no Chromium")
@pytest.mark.parametrize("page", ["index.html", "environments/FingerPress-v0.html"])
def test_headless_chromium_shows_the_page_with_its_images(page, tmp_path):
    """The page is not blank, and its images load: the screenshot differs from one of the same page with its
    images taken out over a sizeable area."""
    assert _chromium(), "DOCS_REQUIRE_BROWSER is set but no Chromium is installed"
    shots = HTML.parent / "screenshots"
    shots.mkdir(exist_ok=True)
    shown = _screenshot((HTML / page).as_uri(), shots / page.replace("/", "-").replace(".html", ".png"))
    bare = HTML / page
    stripped = bare.with_name(f"_noimg_{bare.name}")
    stripped.write_text(re.sub(r"<img [^>]*>", "", bare.read_text()))
    try:
        without = _screenshot(stripped.as_uri(), tmp_path / "without.png")
    finally:
        stripped.unlink()
    assert shown.std() > 20  # text, navigation and pictures, not a blank page
    assert (np.abs(shown - without).sum(axis=2) > 30).mean() > 0.05  # the images cover > 5 % of the view
