"""The sb3-decairl command line: record, train, evaluate, help texts and error exits (tiny budgets)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_decairl.cli import main
from sb3_decairl.demos import JointDemos
from sb3_decairl.dec_airl import DecAIRL


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


@pytest.fixture(scope="module")
def demos_file(workdir):
    path = workdir / "demos.npz"
    assert main(["record", "--pairs", "400", "--seed", "3", "--output", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def model_file(workdir, demos_file):
    path = workdir / "model.zip"
    code = main(["train", str(demos_file), "--timesteps", "256", "--n-envs", "4", "--no-progress",
                 "--output", str(path), "--gen-reward", "shaped"])
    assert code == 0
    return path


def test_record_writes_the_requested_pairs(demos_file, capsys, workdir):
    demos = JointDemos.load(demos_file)
    assert len(demos) == 400
    assert demos.agent_layout.agents == ["robot", "human"]
    out = workdir / "again.npz"
    assert main(["record", "--pairs", "400", "--seed", "3", "--output", str(out)]) == 0
    assert "400" in capsys.readouterr().out
    assert JointDemos.load(out) == demos  # same seed, same demonstrations


def test_train_saves_a_loadable_trainer(model_file, capsys):
    trainer = DecAIRL.load(model_file)
    assert trainer.gen_reward == "shaped"
    assert trainer.num_timesteps >= 256
    obs = np.zeros((1, 26), dtype=np.float32)
    assert trainer.reward(obs, np.zeros((1, 2), dtype=np.int64)).shape == (1,)


def test_evaluate_writes_json_with_clean_and_noisy(model_file, demos_file, workdir, capsys):
    out = workdir / "eval.json"
    code = main(["evaluate", str(model_file), "--demos", str(demos_file), "--episodes", "4", "--json", str(out)])
    assert code == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert set(data) == {"clean", "noisy"}
    for row in data.values():
        assert "lba_demo_robot" in row and "mean_reward" in row


@pytest.mark.parametrize(
    ("command", "options"),
    [
        ("record", ["--pairs", "--episodes", "--output", "--seed"]),
        ("train", ["--timesteps", "--n-envs", "--actor-obs", "--gen-reward", "--no-progress", "--output"]),
        ("evaluate", ["--demos", "--episodes", "--eps", "--json"]),
        ("quickstart", ["--pairs", "--held-out", "--output-dir", "--timesteps"]),
    ],
)
def test_help_of_each_command(command, options, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for option in options:
        assert option in text, option


def test_top_level_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert all(c in text for c in ("record", "train", "evaluate", "quickstart"))


def test_bad_demos_path_exits_2_with_message(tmp_path, capsys):
    missing = tmp_path / "missing.npz"
    with pytest.raises(SystemExit) as exit_info:
        main(["train", str(missing), "--timesteps", "64", "--n-envs", "2", "--no-progress",
              "--output", str(tmp_path / "m.zip")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "train" in err and "missing.npz" in err
    assert not (tmp_path / "m.zip").exists()


def test_bad_model_path_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.zip"
    bad.write_text("not a zip")
    with pytest.raises(SystemExit) as exit_info:
        main(["evaluate", str(bad), "--json", str(tmp_path / "e.json")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "not a trainer file" in err and "bad.zip" in err  # evaluate reads any algorithm's file


def test_invalid_choice_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "x.npz", "--gen-reward", "gail"])
    assert exit_info.value.code == 2
    assert "gail" in capsys.readouterr().err


def test_quickstart_writes_table_json_and_plot(tmp_path, capsys):
    out = tmp_path / "qs"
    code = main(["quickstart", "--pairs", "600", "--timesteps", "1024", "--n-envs", "4", "--episodes", "4",
                 "--no-progress", "--output-dir", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "clean" in printed and "noisy" in printed and "lba_reachable_robot" in printed
    summary = json.loads((out / "quickstart.json").read_text())
    assert set(summary["results"]) == {"clean", "noisy"}
    assert summary["reachable_lba_history"][0]["timesteps"] == 0
    selected = summary["selected_timesteps"]
    best = max(h["score"] for h in summary["held_out_lba_history"])
    assert selected in [h["timesteps"] for h in summary["held_out_lba_history"] if h["score"] == best]
    assert (out / "onion_demos_train.npz").exists()
    assert (out / "lba_curve.png").stat().st_size > 1000
    assert (out / "dec_airl_onion.zip").exists() and (out / "onion_demos.npz").exists()
