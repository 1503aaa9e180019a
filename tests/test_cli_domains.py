"""The command line treats the package's domains and a user's alike (``sb3_decairl.envs.domains``): a domain's expert
is what ``record`` records without ``--expert``, its evaluator what ``evaluate`` reports, and a user's package can
register a domain of its own."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from sb3_decairl.cli import main
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs import domains
from sb3_decairl.envs.domains import Domain, find_domain, register_domain

USER_DOMAIN = '''
import gymnasium as gym

from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.domains import Domain, register_domain
from sb3_decairl.envs.onion.env import OnionSortingEnv, OnionSortingExpert


def make_env(**kwargs):
    return JointEnv(OnionSortingEnv(**kwargs))


def expert(venv):
    return OnionSortingExpert()


def evaluate(trainer, demos, n_episodes, eps, seed):
    return {"mine": {"episodes_asked": n_episodes, "eps": eps}}


if "lab/Line-v0" not in gym.registry:
    gym.register("lab/Line-v0", entry_point=make_env, max_episode_steps=100)
register_domain(Domain("lab_line", "lab/Line-v0", expert="lab_domain:expert", record_envs=2,
                       evaluator="lab_domain:evaluate"))
'''


@pytest.fixture()
def user_domain(tmp_path, monkeypatch):
    (tmp_path / "lab_domain.py").write_text(textwrap.dedent(USER_DOMAIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(domains, "DOMAINS", dict(domains.DOMAINS))  # the registration ends with the test
    return tmp_path


def test_the_onion_line_records_through_the_same_path_as_any_domain(tmp_path, capsys):
    from sb3_decairl.tasks import record_onion_demos

    assert main(["record", "--pairs", "300", "--seed", "5", "--output", str(tmp_path / "d.npz")]) == 0
    assert JointDemos.load(tmp_path / "d.npz") == record_onion_demos(n_pairs=300, seed=5)
    out = capsys.readouterr().out
    assert "of sb3_decairl/OnionSorting-v0" in out and "--pairs cuts the last ones short" in out


def test_feeding_records_by_its_name_with_its_own_expert(tmp_path, capsys):
    pytest.importorskip("pybullet")
    assert main(["record", "--env", "feeding", "--pairs", "60", "--output", str(tmp_path / "f.npz")]) == 0
    demos = JointDemos.load(tmp_path / "f.npz")
    assert len(demos) == 60 and demos.agent_layout.agents == ["robot", "human"]
    assert not demos.agent_layout.is_discrete
    assert "of sb3_decairl/Feeding-v0" in capsys.readouterr().out


def test_a_users_domain_gives_its_expert_and_its_evaluator(user_domain, capsys):
    package = ["--env", "lab_line", "--gym-packages", "lab_domain"]
    assert main(["record", *package, "--pairs", "200", "--output", "d.npz"]) == 0
    demos = JointDemos.load(user_domain / "d.npz")
    assert len(demos) == 200 and demos.n_episodes >= 2  # two copies stepped at once
    assert main(["train", "d.npz", *package, "--timesteps", "256", "--n-envs", "2", "--output", "m.zip",
                 "--no-progress"]) == 0
    assert main(["evaluate", "m.zip", *package, "--episodes", "3", "--eps", "0.2", "--json", "e.json"]) == 0
    assert json.loads((user_domain / "e.json").read_text()) == {"mine": {"episodes_asked": 3, "eps": 0.2}}
    assert find_domain("lab/Line-v0").name == "lab_line"


def test_the_expert_line_gives_the_mean_return_of_the_recorded_episodes(tmp_path, capsys):
    assert main(["record", "--episodes", "3", "--output", str(tmp_path / "d.npz")]) == 0
    demos = JointDemos.load(tmp_path / "d.npz")
    returns = [demos.rewards[demos.episode_index == k].sum() for k in np.unique(demos.episode_index)]
    out = capsys.readouterr().out
    assert f"in 3 episodes" in out and f"mean return over them {np.mean(returns):.2f};" in out
    assert "cuts" not in out  # whole episodes


@pytest.mark.parametrize("kwargs, message", [
    ({"name": "two words", "env_id": "a/B-v0"}, "identifier"),
    ({"name": "x", "env_id": "a/B-v0", "expert": "no_colon"}, "module:attribute"),
    ({"name": "x", "env_id": "a/B-v0", "evaluator": "m:not an attribute"}, "module:attribute"),
    ({"name": "x", "env_id": "a/B-v0", "record_envs": 0}, "positive integer"),
    ({"name": "x", "env_id": "a/B-v0", "record_envs": True}, "positive integer"),
])
def test_a_malformed_domain_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Domain(**kwargs)


def test_a_second_domain_of_a_known_name_or_id_is_refused(monkeypatch):
    monkeypatch.setattr(domains, "DOMAINS", dict(domains.DOMAINS))
    register_domain(domains.DOMAINS["onion"])  # the same entry again: nothing changes
    with pytest.raises(ValueError, match="registered already"):
        register_domain(Domain("onion", "other/Id-v0"))
    with pytest.raises(ValueError, match="registered already"):
        register_domain(Domain("other", "sb3_decairl/Feeding-v0"))


def test_a_domain_part_that_cannot_be_imported_is_a_usage_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(domains, "DOMAINS", dict(domains.DOMAINS))
    domains.DOMAINS["onion"] = Domain("onion", "sb3_decairl/OnionSorting-v0", expert="sb3_decairl.envs.domains:absent")
    with pytest.raises(SystemExit) as info:
        main(["record", "--pairs", "10", "--output", str(tmp_path / "d.npz")])
    assert info.value.code == 2 and "has no attribute 'absent'" in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()  # the usage error came before any recording
