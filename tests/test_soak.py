"""The committed soak record (``benchmarks/results/soak``, made by ``benchmarks/soak.py``): its summary is the one
its finished rounds' chunks give, and what it saw meets the soak's targets (no non-finite observation or
reward, no crash, RSS growth after the warm-up round within 5 MB).  The soak itself runs outside the test
suite, in pieces."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results" / "soak"


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def record():
    if not (RESULTS / "chunks.jsonl").is_file():
        pytest.skip("no soak record committed")
    rows = [json.loads(line) for line in (RESULTS / "chunks.jsonl").read_text().splitlines()]
    return rows, json.loads((RESULTS / "summary.json").read_text())


def test_the_summary_is_that_of_its_chunks(record):
    rows, summary = record
    per_round = {}
    for r in rows:
        per_round[r["round"]] = per_round.get(r["round"], 0) + 1
    complete = [r for r in rows if per_round[r["round"]] == 18]  # a round still running has no summary yet
    recomputed = _soak_module().summarize(complete)
    assert recomputed == summary
    cells = {(r["env_id"], r["actor"]) for r in rows}
    assert len(cells) == 18 and summary["env_kwargs"] == {"randomize": True, "impedance_mode": "variable"}


def test_the_soak_saw_no_non_finite_value_no_crash_and_no_leak(record):
    _, summary = record
    assert summary["nonfinite_obs"] == 0 and summary["nonfinite_reward"] == 0 and summary["crashes"] == 0
    assert summary["max_rss_growth_mb"] is not None and summary["max_rss_growth_mb"] <= 5.0
    assert set(summary["unstable_reasons"]) <= {
        "a velocity above 1000 rad/s (m/s) or not finite",
        "non-finite sensor readings",
    }
