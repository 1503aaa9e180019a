"""The command line treats the package's domains and a user's alike (``sb3_decairl.envs.domains``): a domain's expert
is what ``record`` records without ``--expert``, its evaluator what ``evaluate`` reports, and a user's package can
register a domain of its own."""

from __future__ import annotations

import json
import sys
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


def failing_expert(venv):
    raise RuntimeError("the lab's robot is offline")


def evaluate(trainer, demos, n_episodes, eps, seed):
    return {"mine": {"episodes_asked": n_episodes, "eps": eps}}


def odd_evaluate(trainer, demos, n_episodes, eps, seed):
    return [1, 2]


NOT_CALLABLE = 3


def first_episode_twice(demos):
    return demos.repeat_episodes([int(demos.episode_index[0])], 2)


def failing_step(demos):
    raise RuntimeError("the lab's labels are missing")


def odd_step(demos):
    return {"obs": demos.obs}


if "lab/Line-v0" not in gym.registry:
    gym.register("lab/Line-v0", entry_point=make_env, max_episode_steps=100)
register_domain(Domain("lab_line", "lab/Line-v0", expert="lab_domain:expert", record_envs=2,
                       evaluator="lab_domain:evaluate", demos_step="lab_domain:first_episode_twice"))
'''


@pytest.fixture(autouse=True)
def _domain_table_restored():
    """Each test's registrations end with it."""
    saved = dict(domains.DOMAINS)
    yield
    domains._DOMAINS.clear()
    domains._DOMAINS.update(saved)


@pytest.fixture()
def user_domain(tmp_path, monkeypatch):
    (tmp_path / "lab_domain.py").write_text(textwrap.dedent(USER_DOMAIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "lab_domain", raising=False)  # imported afresh: it registers its domain again
    return tmp_path


@pytest.mark.parametrize("size", [["--pairs", "300"], ["--episodes", "3"]])
def test_the_onion_line_records_through_the_same_path_as_any_domain(size, tmp_path, capsys):
    from sb3_decairl.tasks import record_onion_demos

    assert main(["record", *size, "--seed", "5", "--output", str(tmp_path / "d.npz")]) == 0
    expected = (record_onion_demos(n_pairs=300, seed=5) if size[0] == "--pairs"
                else record_onion_demos(n_episodes=3, seed=5))
    assert JointDemos.load(tmp_path / "d.npz") == expected
    assert "of sb3_decairl/OnionSorting-v0" in capsys.readouterr().out


def test_the_expert_line_leaves_out_the_episodes_pairs_cut_short(tmp_path, capsys):
    assert main(["record", "--pairs", "2000", "--output", str(tmp_path / "d.npz")]) == 0
    demos = JointDemos.load(tmp_path / "d.npz")
    ended = [demos.rewards[demos.episode_index == k].sum() for k in np.unique(demos.episode_index)][:-8]
    out = capsys.readouterr().out
    assert f"mean return {np.mean(ended):.2f} over the {len(ended)} episodes that ended, 8 cut short" in out
    assert main(["record", "--pairs", "20", "--output", str(tmp_path / "e.npz")]) == 0  # 8 copies, none ends
    assert "no recorded episode ended" in capsys.readouterr().out


def test_feeding_records_by_its_name_with_its_own_expert(tmp_path, capsys):
    pytest.importorskip("pybullet")
    assert main(["record", "--env", "feeding", "--pairs", "60", "--output", str(tmp_path / "f.npz")]) == 0
    demos = JointDemos.load(tmp_path / "f.npz")
    assert len(demos) == 60 and demos.agent_layout.agents == ["robot", "human"]
    assert not demos.agent_layout.is_discrete
    assert "of sb3_decairl/Feeding-v0" in capsys.readouterr().out


def test_a_users_domain_gives_its_expert_and_its_evaluator(user_domain, capsys):
    package = ["--env", "lab_line", "--gym-packages", "lab_domain"]
    assert main(["record", *package, "--pairs", "200", "--as-recorded", "--output", "d.npz"]) == 0
    demos = JointDemos.load(user_domain / "d.npz")
    assert len(demos) == 200 and demos.n_episodes >= 2  # two copies stepped at once
    assert main(["train", "d.npz", *package, "--timesteps", "256", "--n-envs", "2", "--output", "m.zip",
                 "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["evaluate", "m.zip", *package, "--episodes", "3", "--eps", "0.2", "--json", "e.json"]) == 0
    assert json.loads((user_domain / "e.json").read_text()) == {"mine": {"episodes_asked": 3, "eps": 0.2}}
    table = capsys.readouterr().out
    assert "episodes_asked" in table and "0.2" in table  # a domain's own metrics are printed too
    assert find_domain("lab/Line-v0").name == "lab_line"


def test_record_writes_the_demonstrations_after_the_domains_step_unless_as_recorded(user_domain, capsys):
    package = ["--env", "lab_line", "--gym-packages", "lab_domain"]
    assert main(["record", *package, "--pairs", "200", "--seed", "3", "--as-recorded", "--output", "raw.npz"]) == 0
    assert main(["record", *package, "--pairs", "200", "--seed", "3", "--output", "d.npz"]) == 0
    raw, written = JointDemos.load(user_domain / "raw.npz"), JointDemos.load(user_domain / "d.npz")
    first = raw.episode_index == raw.episode_index[0]
    assert len(written) == 200 + first.sum() and written.n_episodes == raw.n_episodes + 1
    np.testing.assert_array_equal(written.obs, np.concatenate([raw.obs, raw.obs[first]]))
    out = capsys.readouterr().out
    assert f"makes {len(written)} pairs in {written.n_episodes} episodes" in out and "lab_domain:first_episode_twice" in out
    assert out.count("recorded 200 joint state-action pairs") == 2  # the recording's own count, then the step's


def test_feeding_records_its_recipes_demonstrations():
    assert domains.DOMAINS["feeding"].demos_step == "sb3_decairl.envs.feeding.training:weigh_swing_starts"


def test_the_expert_line_gives_the_mean_return_of_the_recorded_episodes(tmp_path, capsys):
    assert main(["record", "--episodes", "3", "--output", str(tmp_path / "d.npz")]) == 0
    demos = JointDemos.load(tmp_path / "d.npz")
    returns = [demos.rewards[demos.episode_index == k].sum() for k in np.unique(demos.episode_index)]
    out = capsys.readouterr().out
    assert "in 3 episodes" in out and f"mean return {np.mean(returns):.2f} over the 3 episodes that ended;" in out


@pytest.mark.parametrize("domain, argv, message", [
    ('Domain("lab_line", "lab/Line-v0", expert="lab_domain:failing_expert")', ["record"],
     "the lab_line domain's expert 'lab_domain:failing_expert' failed: RuntimeError: the lab's robot is offline"),
    ('Domain("lab_line", "lab/Line-v0", expert="lab_domain:NOT_CALLABLE")', ["record"], "is a int, not a function"),
    ('Domain("lab_x", "lab/Unregistered-v0", expert="lab_domain:expert")', ["record"],
     "the lab_x domain's env 'lab/Unregistered-v0' is not a registered gymnasium id"),
    ('Domain("lab_line", "lab/Line-v0", evaluator="lab_domain:odd_evaluate")', ["evaluate", "m.zip"],
     "returned list '[1, 2]', not {row name: {metric: value}}"),
    ('Domain("lab_line", "lab/Line-v0", expert="lab_domain:expert", demos_step="lab_domain:failing_step")', ["record"],
     "demos_step 'lab_domain:failing_step' failed: RuntimeError: the lab's labels are missing"),
    ('Domain("lab_line", "lab/Line-v0", expert="lab_domain:expert", demos_step="lab_domain:odd_step")', ["record"],
     "returned dict, not JointDemos of the recorded layout"),
    ('Domain("lab_line", "lab/Line-v0", expert="lab_domain:expert", demos_step="lab_domain:absent")', ["record"],
     "has no attribute 'absent'"),
])
def test_a_users_broken_domain_is_one_line_and_exit_2(domain, argv, message, user_domain, capsys):
    module = f"lab_broken_{abs(hash(domain)) % 10**8}"  # a module of its own per case (imports are cached)
    (user_domain / f"{module}.py").write_text(f"import lab_domain\nfrom sb3_decairl.envs.domains import Domain, "
                                               f"register_domain\nregister_domain({domain}, replace=True)\n")
    if argv[0] == "evaluate":
        package = ["--env", "lab_line", "--gym-packages", "lab_domain"]
        main(["record", *package, "--pairs", "100", "--output", "d.npz"])
        main(["train", "d.npz", *package, "--timesteps", "256", "--n-envs", "2", "--output", "m.zip", "--no-progress"])
        capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        name = domain.split('"')[1]
        main([*argv, "--env", name, "--gym-packages", module, *(["--output", "x.npz"] if argv == ["record"] else [])])
    err = capsys.readouterr().err
    assert info.value.code == 2 and message in err and err.count("\n") == 1, err
    assert not (user_domain / "x.npz").exists()


def test_a_package_that_fails_on_import_and_a_malformed_expert_are_usage_errors(user_domain, capsys):
    (user_domain / "lab_raises.py").write_text("raise RuntimeError('no licence server')\n")
    for argv, message in ((["record", "--gym-packages", "lab_raises"], "failed on import (RuntimeError: no licence server)"),
                          (["record", "--expert", "nocolon"], "--expert 'nocolon' is not MODULE:ATTRIBUTE"),
                          (["evaluate", "m.zip", "--env", "sb3_decairl/Feeding-v0", "--demos", "d.npz"], "has none")):
        for name in ("m.zip", "d.npz"):
            (user_domain / name).write_bytes(b"x")
        with pytest.raises(SystemExit) as info:
            main(argv)
        err = capsys.readouterr().err
        assert info.value.code == 2 and message in err and err.count("\n") == 1, err


def test_the_domain_table_is_read_only_and_an_entry_can_be_replaced(monkeypatch):
    with pytest.raises(TypeError):
        domains.DOMAINS["x"] = Domain("x", "a/B-v0")  # type: ignore[index]
    register_domain(Domain("lab", "lab/A-v0"))
    register_domain(Domain("lab", "lab/A-v0", record_envs=3), replace=True)
    assert find_domain("lab").record_envs == 3 and find_domain("lab/A-v0").name == "lab"
    import sb3_decairl.cli as cli

    assert cli.DOMAINS["lab"] == "lab/A-v0"  # the command line's view follows the table


@pytest.mark.parametrize("kwargs, message", [
    ({"name": "two words", "env_id": "a/B-v0"}, "identifier"),
    ({"name": "x", "env_id": "a/B-v0", "expert": "no_colon"}, "module:attribute"),
    ({"name": "x", "env_id": "a/B-v0", "evaluator": "m:not an attribute"}, "module:attribute"),
    ({"name": "x", "env_id": "a/B-v0", "demos_step": "m.:step"}, "module:attribute"),
    ({"name": "x", "env_id": "a/B-v0", "record_envs": 0}, "positive integer"),
    ({"name": "x", "env_id": "a/B-v0", "record_envs": True}, "positive integer"),
    ({"name": "x", "env_id": ""}, "gymnasium id"),
])
def test_a_malformed_domain_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Domain(**kwargs)


def test_a_domain_part_must_be_a_string_and_numpy_counts_are_taken():
    with pytest.raises(TypeError, match="'module:attribute' string"):
        Domain("x", "a/B-v0", expert=3)
    assert Domain("x", "a/B-v0", record_envs=np.int64(2)).record_envs == 2


def test_a_second_domain_of_a_known_name_or_id_is_refused(monkeypatch):
    register_domain(domains.DOMAINS["onion"])  # the same entry again: nothing changes
    with pytest.raises(ValueError, match="its name is the onion domain's"):
        register_domain(Domain("onion", "other/Id-v0"))
    with pytest.raises(ValueError, match="its id is the feeding domain's"):
        register_domain(Domain("other", "sb3_decairl/Feeding-v0"))


def test_a_domain_part_that_cannot_be_imported_is_a_usage_error(monkeypatch, tmp_path, capsys):
    register_domain(Domain("onion", "sb3_decairl/OnionSorting-v0", expert="sb3_decairl.envs.domains:absent"),
                    replace=True)
    with pytest.raises(SystemExit) as info:
        main(["record", "--pairs", "10", "--output", str(tmp_path / "d.npz")])
    assert info.value.code == 2 and "has no attribute 'absent'" in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()  # the usage error came before any recording


def test_the_onion_tables_keep_their_columns(tmp_path, capsys):
    from sb3_decairl.cli import _print_evaluation

    _print_evaluation({"clean": {"lba_reachable_robot": 1.0, "mean_reward": 86.2, "std_reward": 2.3, "n_episodes": 100,
                                 "episode_rewards": [1.0, 2.0]}})
    header = capsys.readouterr().out.splitlines()[0].split()
    assert header == ["lba_reachable_robot", "mean_reward"]  # the evaluation's extras stay in the JSON


def test_a_signal_inside_a_parts_import_stops_the_run_as_a_signal(monkeypatch):
    import signal

    import sb3_decairl.cli as cli

    def interrupted_import(spec):
        monkeypatch.setattr(cli._SIGNALS, "raised", signal.SIGINT)
        raise ImportError("initialization failed")  # what an extension's init gives when Ctrl-C lands inside it

    monkeypatch.setattr(domains, "import_attribute", interrupted_import)
    try:  # (pytest.raises lets a KeyboardInterrupt through to stop the session)
        cli._part("sb3_decairl.envs.onion.tasks:evaluate_onion", "the onion domain's evaluator")
        stopped = None
    except KeyboardInterrupt as error:
        stopped = error
    assert type(stopped) is KeyboardInterrupt
    monkeypatch.setattr(cli._SIGNALS, "raised", None)
    monkeypatch.setattr(domains, "import_attribute", lambda spec: (_ for _ in ()).throw(ImportError("initialization failed")))
    with pytest.raises(cli.UsageError, match=r"the onion domain's evaluator 'x:y' cannot be found \(initialization"):
        cli._part("x:y", "the onion domain's evaluator")
