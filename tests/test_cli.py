"""The command line: `dlrhit-gym reproduce` and `dlrhit-gym identify` end to end."""

from __future__ import annotations

import json

import pytest

from dlrhit_gym.cli import main


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_reproduce_writes_figures_and_summary(reproduced):
    out, summary = reproduced
    for name in summary["figures"]:
        assert (out / name).stat().st_size > 10_000
    assert summary["wall_time_s"] < 120


def test_reproduce_meets_the_papers_results(reproduced):
    _, s = reproduced
    wall = s["fig3_wall"]
    assert wall["gap_m"] == pytest.approx(0.011, abs=1e-6)
    assert 0 < wall["steady_force_n"] <= wall["commanded_force_n"] * 1.05
    assert max(s["fig4_static_error_mm"]["friction_compensation_ekf"]) < 0.2
    # compensation helps: without it the worst axis is clearly worse
    assert max(s["fig4_static_error_mm"]["no_compensation"]) > max(
        s["fig4_static_error_mm"]["friction_compensation_ekf"]
    )
    assert s["observer"]["rmse_ekf"] < 0.5 * s["observer"]["rmse_fd"]


def test_identify_prints_identified_against_true(capsys):
    main(["identify", "--duration", "3", "--json"])
    lines = capsys.readouterr().out.strip().splitlines()
    res = json.loads(lines[-1])
    assert res["motors"] == ["index_middle", "index_a", "index_b"]
    err = res["max_relative_error"]
    # from quantized encoder differences and noisy torque sensors, windowed least squares (30)
    assert err["inertia"] < 0.05 and err["coulomb"] < 0.1 and err["viscous"] < 0.3
    assert any("index_a" in line for line in lines[:-1])


def test_bad_subcommand_exits_with_usage():
    with pytest.raises(SystemExit):
        main(["fly"])
