"""The command line: `dlrhit-gym reproduce` and `dlrhit-gym identify` end to end, help texts, task names,
and clear errors (missing extras, an empty --replot folder)."""

from __future__ import annotations

import json
import sys
import time

import pytest

from dlrhit_gym.cli import _parser, main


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
    # a rigid wall: the force of K_x in series with the joint springs (the friction band is about 8 % of it)
    assert wall["steady_force_n"] == pytest.approx(wall["predicted_force_n"], rel=0.1)
    assert 0 < wall["wall_penetration_m"] < 0.05e-3 * wall["steady_force_n"] / 2.0
    assert max(s["fig4_static_error_mm"]["friction_compensation_ekf"]) < 0.2
    # compensation helps: without it the worst axis is clearly worse
    assert max(s["fig4_static_error_mm"]["no_compensation"]) > max(
        s["fig4_static_error_mm"]["friction_compensation_ekf"]
    )
    assert s["observer"]["rmse_ekf"] < 0.5 * s["observer"]["rmse_fd"]
    # the identified motor model in the loop keeps the paper's static error
    assert max(s["identified_in_the_loop"]["max_static_error_mm"]) < 0.2
    # the springs in series soften the felt stiffness more the stiffer the command; compensation takes that out
    felt = s["felt_stiffness"]
    stiff = felt["stiffness"].index(2000.0)
    assert felt["plain"][stiff] < 0.75 < 0.9 < felt["compensated"][stiff] <= 1.05


def test_identify_prints_identified_against_true(capsys):
    main(["identify", "--duration", "3", "--json"])
    lines = capsys.readouterr().out.strip().splitlines()
    res = json.loads(lines[-1])
    assert res["motors"] == ["index_middle", "index_a", "index_b"]
    err = res["max_relative_error"]
    # from quantized encoder differences and noisy torque sensors, windowed least squares (30)
    assert err["inertia"] < 0.05 and err["coulomb"] < 0.1 and err["viscous"] < 0.3
    assert any("index_a" in line for line in lines[:-1])


def test_identified_parameters_reach_the_controller(tmp_path, capsys):
    """`identify --out FILE` → Hand(friction_params=FILE) and the envs' friction_params: the controller's B, β,
    α are the identified ones, and with them the static error after a push stays within the paper's 0.2 mm."""
    import gymnasium as gym
    import numpy as np

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym import Hand
    from dlrhit_gym.sim import kernel_args

    path = tmp_path / "friction.json"
    main(["identify", "--duration", "3", "--out", str(path), "--json"])
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    stored = json.loads(path.read_text())["motors"]
    assert list(stored) == res["motors"] and [stored[m] for m in res["motors"]] == res["identified"]
    hand = Hand(fingers=("index",), seed=1, friction_params=path)
    constants = kernel_args.constants(hand)
    np.testing.assert_array_equal(constants.b_motor, [p["inertia"] for p in res["identified"]])
    np.testing.assert_array_equal(constants.fric_fixed, [[p["viscous"], p["coulomb"]] for p in res["identified"]])
    assert not np.array_equal(constants.b_motor, np.asarray(hand.params.drive.inertia))  # not the plant's own
    hand.set_target(hand.target, stiffness=[[500.0] * 3])
    x_d = hand.target[0]
    worst = 0.0
    for push in ([1.5, 0, 0], [0, -1.5, 0], [0, 0, 1.5]):
        hand.apply_tip_force([push], 0.3)
        hand.run(1.0)
        worst = max(worst, float(np.abs(hand.tip_position()[0] - x_d).max()))
    assert worst < 2e-4
    env = gym.make("DLRHit/FingerReach-v0", friction_params=str(path)).unwrapped
    assert [p.inertia for p in env.hand.friction_params] == [p["inertia"] for p in res["identified"]]
    with pytest.raises(ValueError, match="friction_params"):
        Hand(fingers=("thumb",), friction_params=path)  # the file has the index finger only


def test_bad_subcommand_exits_with_usage():
    with pytest.raises(SystemExit):
        main(["fly"])


def test_identify_prints_an_aligned_table(capsys):
    main(["identify", "--duration", "1"])
    lines = capsys.readouterr().out.strip().splitlines()
    table = [line for line in lines if line.startswith("|")]
    assert len(table) == 2 + 3  # header, rule, one row per motor
    assert len({len(line) for line in table}) == 1  # aligned
    assert all(line.count("|") == 8 for line in table)  # 7 columns, each between pipes
    assert "α true" in table[0] and "index_middle" in table[2]


# ---------------------------------------------------------------- help and arguments (no simulation)
def _help(argv, capsys) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


def test_top_level_help_says_what_the_tool_does(capsys):
    text = _help([], capsys)
    assert "DLR/HIT Hand" in text and "examples:" in text
    assert "dlrhit-gym train FingerReach" in text and "DLRHit/<task>-v0" in text


def test_subcommand_help_documents_every_option(capsys):
    ev = _help(["evaluate"], capsys)
    assert "FingerPress" in ev and "DLRHit/<task>-v0" in ev  # the task's choices
    for option in ("--episodes", "--seed", "--video", "--threads"):
        line = next(line for line in ev.splitlines() if line.strip().startswith(option))
        assert len(line.split()) > 2, f"{option} has no help"
    tr = _help(["train"], capsys)
    for option in ("--eval-every", "--threads", "--seed", "--n-envs"):
        assert option in tr
    bench = _help(["bench"], capsys)
    assert "rest" not in bench and "gains" in bench and "throughput" in bench


@pytest.mark.parametrize(
    "task", ["FingerPress", "fingerpress", "DLRHit/FingerPress-v0", "dlrhit_gym:DLRHit/FingerPress-v0"]
)
def test_tasks_by_name_or_gymnasium_id(task):
    parser, _ = _parser()
    assert parser.parse_args(["evaluate", task, "--scripted"]).task == "FingerPress"
    assert parser.parse_args(["train", task]).task == "FingerPress"


def test_bare_bench_names_only_the_benchmark(capsys):
    with pytest.raises(SystemExit):
        main(["bench"])
    err = capsys.readouterr().err
    assert "BENCHMARK" in err and "rest" not in err


def test_unknown_task_lists_the_tasks(capsys):
    with pytest.raises(SystemExit) as e:
        main(["evaluate", "DLRHit/Juggle-v0", "--scripted"])
    assert e.value.code == 2
    assert "FingerReach" in capsys.readouterr().err


def test_threads_default_to_one():
    parser, _ = _parser()
    assert parser.parse_args(["train", "FingerReach"]).threads == 1
    assert parser.parse_args(["evaluate", "FingerReach", "--baseline", "--threads", "2"]).threads == 2


# ---------------------------------------------------------------- clear errors
@pytest.mark.parametrize(
    "argv", [["train", "FingerReach", "--steps", "10"], ["evaluate", "FingerReach", "--baseline", "--episodes", "1"]]
)
def test_missing_rl_extra_names_the_extra(argv, monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import fails as if not installed
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "pip install 'dlrhit-gym[rl]'" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()  # failed before writing anything


def test_missing_video_extra_fails_before_the_episodes(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "imageio", None)
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main(["evaluate", "FingerReach", "--scripted", "--video", str(tmp_path / "ep.mp4")])
    assert e.value.code == 2
    assert "pip install 'dlrhit-gym[video]'" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 5  # 50 episodes would take far longer


def test_video_is_written_and_its_path_printed(tmp_path, capsys):
    video = tmp_path / "reach.gif"
    assert (
        main(["evaluate", "dlrhit_gym:DLRHit/FingerReach-v0", "--scripted", "--episodes", "1", "--video", str(video)])
        == 0
    )
    out = capsys.readouterr().out
    assert video.stat().st_size > 1000 and str(video.resolve()) in out
    assert out.strip().splitlines()[-1].startswith("success rate 100.0%, mean return")


def test_replot_of_an_empty_folder_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["bench", "gains", "--replot", "--out", str(tmp_path)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "no gains.csv" in err and "Traceback" not in err


# ---------------------------------------------------------------- --env-kwargs
def _json_line(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_evaluate_under_env_kwargs_uses_and_records_them(capsys):
    """`--env-kwargs` reaches gym.make (the episodes are those of the API with the same kwargs, and differ from
    the default's), the JSON records the kwargs and a command that reproduces them, and bare words are strings."""
    from dlrhit_gym.rl.evaluation import evaluate

    argv = ["evaluate", "FingerPress", "--scripted", "--episodes", "2", "--seed", "7", "--json"]
    kwargs = ["randomize=True", "force_range=(2.0, 2.5)", "impedance_mode=variable_kp"]
    assert main([*argv, "--env-kwargs", *kwargs]) == 0
    got = _json_line(capsys)
    want = {"randomize": True, "force_range": (2.0, 2.5), "impedance_mode": "variable_kp"}
    api = evaluate("FingerPress", scripted=True, episodes=2, seed=7, env_kwargs=want)
    assert got["episode_returns"] == api["episode_returns"]
    assert got["env_kwargs"] == {**json.loads(json.dumps(api["env_kwargs"]))}
    assert got["env_kwargs"]["randomize"] is True and got["env_kwargs"]["impedance_mode"] == "variable_kp"
    assert 2.0 <= got["metrics"]["target_force"] <= 2.5  # the force range reached the task
    assert main(argv) == 0
    assert _json_line(capsys)["episode_returns"] != got["episode_returns"]
    again = got["command"].split()[1:]  # the recorded command reproduces the run
    assert main(again[: again.index("--env-kwargs")] + ["--env-kwargs", *kwargs, "--json"]) == 0
    assert _json_line(capsys)["episode_returns"] == got["episode_returns"]


@pytest.mark.parametrize("command", [["evaluate", "FingerPress", "--scripted"], ["collect", "FingerPress"]])
def test_unknown_or_malformed_env_kwargs_are_clear_errors(command, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main([*command, "--env-kwargs", "force_limt=6"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "force_limt" in err and "force_limit" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as e:
        main([*command, "--env-kwargs", "randomize"])
    assert e.value.code == 2 and "KEY=VALUE" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # failed before writing anything
