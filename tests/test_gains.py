"""The controller-gain benchmark: physical facts of its measurements, the sweep runner, determinism."""

from __future__ import annotations

import csv
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from dlrhit_gym.bench import design, gains, report, runners
from dlrhit_gym.bench.design import NOMINAL, RunConfig
from dlrhit_gym.bench.protocol import Protocol, measure
from dlrhit_gym.sim.stability import check_gains

REQUIRED = ("stiffness", "damping_ratio", "static_error_mm", "settling_time_s", "overshoot", "peak_force_n")
OTHERS = (
    "inertia_scale",
    "friction_compensation",
    "observer",
    "sensor_noise",
    "control_hz",
    "steady_force_error_n",
    "peak_motor_torque_nm",
    "unstable",
)
# a short protocol for the runner tests (the physics tests use the benchmark's own)
SHORT = Protocol(
    step_window=0.6, push_hold=0.2, push_settle=0.4, wall_hold=0.3, oscillation_velocity=0.3, oscillation_tip=1e-3
)


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) or a[k] == b[k] for k in a
    )


@pytest.fixture(scope="module")
def runs() -> dict[str, dict]:
    """A handful of full benchmark runs (about 1 s each)."""
    cfgs = {
        "nominal": NOMINAL,
        "low_xi": dataclasses.replace(NOMINAL, damping_ratio=0.3),
        "high_xi": dataclasses.replace(NOMINAL, damping_ratio=1.0),
        "soft": dataclasses.replace(NOMINAL, stiffness=150.0, damping_ratio=1.0),
        "stiff": dataclasses.replace(NOMINAL, stiffness=1500.0, damping_ratio=1.0),
        "no_comp": dataclasses.replace(NOMINAL, friction_compensation=False),
        "corner": dataclasses.replace(NOMINAL, stiffness=2000.0, inertia_scale=0.1, control_hz=500.0),
    }
    return {k: measure(c) for k, c in cfgs.items()}


# ---------------------------------------------------------------- physical facts
def test_nominal_gains_are_stable_and_meet_the_paper(runs):
    r = runs["nominal"]
    assert not r["unstable"], r["unstable_reason"]
    assert r["static_error_mm"] < 0.2  # Fig. 4: < 0.2 mm after release, friction compensation on
    assert 0.02 < r["settling_time_s"] < 0.5 and r["overshoot"] < 0.1
    assert check_gains(NOMINAL.stiffness, NOMINAL.damping_ratio, NOMINAL.inertia_scale, NOMINAL.control_hz) is None


def test_more_damping_less_overshoot(runs):
    assert runs["low_xi"]["overshoot"] > 0.15  # ξ = 0.3: a lightly damped second-order response
    assert runs["high_xi"]["overshoot"] < 0.02
    assert runs["high_xi"]["overshoot"] < runs["nominal"]["overshoot"] < runs["low_xi"]["overshoot"]


def test_stiffer_is_faster_more_accurate_and_hits_harder(runs):
    soft, stiff = runs["soft"], runs["stiff"]
    assert stiff["rise_time_s"] < 0.7 * soft["rise_time_s"]  # ω ∝ √K: the stiff one rises about 3× faster
    assert stiff["settling_time_s"] < soft["settling_time_s"]
    assert stiff["static_error_mm"] < soft["static_error_mm"]  # the friction band divided by K
    assert stiff["peak_force_n"] > 2 * soft["peak_force_n"]


def test_wall_force_follows_the_series_stiffness_prediction(runs):
    for key in ("soft", "nominal", "stiff"):
        r = runs[key]
        # K_x in series with the transmission springs; short of it by at most the friction band
        assert abs(r["steady_force_error_n"]) < 0.2 * r["predicted_force_n"] + 0.1, r
        assert r["peak_force_n"] >= r["steady_force_n"] > 0


def test_friction_compensation_reduces_the_static_error(runs):
    assert runs["no_comp"]["static_error_mm"] > 2 * runs["nominal"]["static_error_mm"]


def test_unstable_corner_is_unstable_in_simulation_and_flagged(runs):
    r = runs["corner"]
    assert r["unstable"] and ("oscillation" in r["unstable_reason"] or "diverged" in r["unstable_reason"])
    assert r["torque_saturated"]  # the limit cycle runs into the motor torque limits
    assert check_gains(2000.0, 0.7, 0.1, 500.0) is not None


# ---------------------------------------------------------------- the sweep
def test_design_covers_every_factor_without_duplicates():
    full, groups = design.design()
    assert len(full) == len(set(full)) == len(groups)
    for f, levels in (
        ("stiffness", design.STIFFNESS_FULL),
        ("damping_ratio", design.DAMPING_FULL),
        ("inertia_scale", design.INERTIA_SCALES),
        ("control_hz", design.CONTROL_RATES),
        ("sensor_noise", design.NOISE_LEVELS),
        ("observer", ("ekf", "fd")),
        ("friction_compensation", (True, False)),
    ):
        assert {getattr(c, f) for c in full} == set(levels), f
    quick, _ = design.design(quick=True)
    assert len(quick) < len(full) / 5
    # the stability grid is complete
    stab = {c for c in full if "stability" in groups[c]}
    assert len(stab) == 9 * 5 * 4 * 4


def test_cli_quick_subset_writes_csv_figures_and_report(tmp_path):
    out = tmp_path / "g"
    assert gains.main(["--quick", "--out", str(out), "--workers", "1", "--limit", "3", "--no-progress"]) == 0
    with open(out / "gains.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3
    assert set(REQUIRED + OTHERS) <= set(rows[0])
    assert all(float(r["settling_time_s"]) > 0 and float(r["peak_force_n"]) > 0 for r in rows)
    assert (out / "heatmaps.png").stat().st_size > 10_000 and (out / "step_responses.png").exists()
    assert "| K_x [N/m] |" in (out / "report.md").read_text()
    back = report.read_csv(out / "gains.csv")
    assert back[0]["observer"] == "ekf" and back[0]["friction_compensation"] is True


def _configs() -> list[RunConfig]:
    return [
        dataclasses.replace(NOMINAL, stiffness=300.0, seed=1),
        dataclasses.replace(NOMINAL, observer="fd", sensor_noise=3.0),
        dataclasses.replace(NOMINAL, inertia_scale=0.1, control_hz=500.0),  # unstable
        dataclasses.replace(NOMINAL, friction_compensation=False, control_hz=2500.0, sensor_noise=0.0),
    ]


@pytest.fixture(scope="module")
def serial() -> list[dict]:
    return runners.run_local(_configs(), workers=1, protocol=SHORT, progress=False)


def test_parallel_workers_give_the_serial_numbers(serial):
    parallel = runners.run_local(_configs(), workers=2, protocol=SHORT, progress=False)
    assert [r["stiffness"] for r in parallel] == [c.stiffness for c in _configs()]  # in the order asked
    assert all(_same(a, b) for a, b in zip(serial, parallel, strict=True))
    assert serial[2]["unstable"] and not serial[0]["unstable"]


def test_ray_local_gives_the_serial_numbers(serial):
    pytest.importorskip("ray")
    rows = runners.run_ray(_configs(), "local", workers=2, protocol=SHORT, progress=False)
    assert all(_same(a, b) for a, b in zip(serial, rows, strict=True))


def test_ray_missing_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray → ImportError
    assert gains.main(["--quick", "--ray", "local", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "pip install 'dlrhit-gym[ray]'" in capsys.readouterr().err


def test_runs_as_a_script():
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "gains.py"
    res = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "--ray" in res.stdout and "--workers" in res.stdout
