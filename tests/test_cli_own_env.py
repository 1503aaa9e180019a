"""``sb3-decairl record / train / evaluate --env <id> --gym-packages <package>`` on a researcher's own registered joint
env (here a package written by the test, registering the onion line's PettingZoo env under its own id)."""

from __future__ import annotations

import json
import textwrap

import pytest

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.cli import main

PACKAGE = '''
import gymnasium as gym

from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.onion.env import OnionSortingEnv, OnionSortingExpert


def make_env(**kwargs):
    return JointEnv(OnionSortingEnv(**kwargs))


def make_expert(venv):
    expert = OnionSortingExpert()
    return lambda obs: expert.predict(obs, deterministic=True)[0]  # a plain callable


if "mytask/Line-v0" not in gym.registry:
    gym.register("mytask/Line-v0", entry_point=make_env, max_episode_steps=100)
'''


@pytest.fixture()
def package(tmp_path, monkeypatch):
    (tmp_path / "mytask_envs.py").write_text(textwrap.dedent(PACKAGE))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    return ["--env", "mytask/Line-v0", "--gym-packages", "mytask_envs"]


def test_record_train_evaluate_on_a_registered_env_of_ones_own(package, tmp_path, capsys):
    main(["record", *package, "--expert", "mytask_envs:make_expert", "--pairs", "400", "--output", "d.npz"])
    assert "expert's mean return" in capsys.readouterr().out
    main(["train", "d.npz", *package, "--timesteps", "256", "--n-envs", "2", "--output", "m.zip", "--no-progress"])
    assert load_trainer(tmp_path / "m.zip").num_timesteps >= 256
    main(["evaluate", "m.zip", *package, "--episodes", "4", "--json", "e.json"])
    results = json.loads((tmp_path / "e.json").read_text())
    assert set(results["clean"]) >= {"mean_reward", "mean_steps"}


def test_an_unknown_env_or_package_and_a_missing_expert_are_usage_errors(package, capsys):
    for argv, message in ((["record", "--env", "nope/Nothing-v0"], "is neither a domain (feeding, onion) nor a registered gymnasium id"),
                          (["record", "--env", "x/Y-v0", "--gym-packages", "no_such_package"], "cannot be imported"),
                          (["record", *package, "--pairs", "10"], "needs --expert MODULE:FACTORY")):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2 and message in capsys.readouterr().err
