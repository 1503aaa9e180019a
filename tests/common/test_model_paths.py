"""One path rule for every model file, SB3's: ``.zip`` is added only when the name has no suffix, and ``load(p)``
opens what ``save(p)`` wrote (every trainer, ``LocalPolicy``, DecPPO and the command line)."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer
from sb3_decairl.cli import main
from sb3_decairl.persistence.archive import model_load_path, model_save_path
from sb3_decairl.dec_ppo import LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

ONION = "sb3_decairl/OnionSorting-v0"


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(300)


@pytest.mark.parametrize(("given", "written"), [("model", "model.zip"), ("model.zip", "model.zip"),
                                                 ("model.v2", "model.v2"), ("run.1", "run.1"), ("a/b.c/m", "a/b.c/m.zip")])
def test_the_rule_is_sb3s(tmp_path, given, written):
    assert model_save_path(tmp_path / given) == tmp_path / written


def test_load_path_prefers_the_exact_name_and_refuses_what_is_not_a_file(tmp_path):
    (tmp_path / "m.zip").write_bytes(b"x")
    assert model_load_path(tmp_path / "m") == tmp_path / "m.zip"
    (tmp_path / "m").write_bytes(b"y")
    assert model_load_path(tmp_path / "m") == tmp_path / "m"  # the name given wins, as in SB3's load
    with pytest.raises(FileNotFoundError, match="no DecAIRL file"):
        model_load_path(tmp_path / "other", "DecAIRL")
    with pytest.raises(ValueError, match="is a directory"):
        model_load_path(tmp_path, "DecAIRL")


def _trainer(algo, demos):
    return algorithm_class(algo)(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16) \
        if algo != "supersuit_ppo" else algorithm_class(algo)(ONION, demos, seed=0, n_steps=16, batch_size=16)


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_every_trainer_loads_what_it_saved_under_any_name(algo, demos, tmp_path):
    trainer = _trainer(algo, demos)
    obs = demos.obs[:20]
    expected = trainer.predict(obs, deterministic=True)[0]
    trainer.save(tmp_path / "model.v2")
    trainer.save(tmp_path / "run.1")
    trainer.save(tmp_path / "plain")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.v2", "plain.zip", "run.1"]
    for name in ("model.v2", "run.1", "plain", "plain.zip"):
        loaded = type(trainer).load(tmp_path / name)
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)
        assert type(load_trainer(tmp_path / name)) is type(trainer)


def test_decairl_load_never_opens_a_file_it_did_not_write(demos, tmp_path):
    """``load("model.v2")`` once opened ``model.zip``: an unrelated file beside it must not be taken."""
    DecAIRL(OnionSortingVecEnv(n_envs=2, seed=1), demos, seed=1, n_steps=16, batch_size=16).save(tmp_path / "model")
    mine = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16)
    mine.save(tmp_path / "model.v2")
    loaded = DecAIRL.load(tmp_path / "model.v2")
    for a, b in zip(loaded.gen_algo.policy.state_dict().values(), mine.gen_algo.policy.state_dict().values()):
        assert np.array_equal(a.numpy(), b.numpy())
    with pytest.raises(FileNotFoundError):
        DecAIRL.load(tmp_path / "model.v3")


def test_local_policy_and_dec_ppo_follow_the_rule(demos, tmp_path):
    trainer = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16)
    robot = trainer.agent_policy("robot")
    robot.save(tmp_path / "robot.v1")
    robot.save(tmp_path / "robot")
    assert (tmp_path / "robot.v1").is_file() and (tmp_path / "robot.zip").is_file()
    obs = demos.obs[:10, : trainer.agent_layout.obs_dims[0]]
    for name in ("robot.v1", "robot"):
        np.testing.assert_array_equal(LocalPolicy.load(tmp_path / name).predict(obs, deterministic=True)[0],
                                      robot.predict(obs, deterministic=True)[0])
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(n_envs=2, seed=0), n_steps=16, batch_size=16, seed=0)
    ppo.save(tmp_path / "ppo.v1")
    ppo.save(tmp_path / "ppo")
    assert (tmp_path / "ppo.v1").is_file() and (tmp_path / "ppo.zip").is_file()
    assert DecPPO.load(tmp_path / "ppo.v1").num_timesteps == DecPPO.load(tmp_path / "ppo").num_timesteps == 0


def test_the_command_line_writes_and_reads_by_the_same_rule(tmp_path, capsys):
    record_onion_demos(n_pairs=300, seed=0).save(tmp_path / "d.npz")
    main(["train", str(tmp_path / "d.npz"), "--timesteps", "64", "--n-envs", "2", "--output", str(tmp_path / "m.v2"),
          "--no-progress"])
    assert (tmp_path / "m.v2").is_file() and not (tmp_path / "m.v2.zip").exists()
    main(["train", str(tmp_path / "d.npz"), "--timesteps", "64", "--n-envs", "2", "--output", str(tmp_path / "m"),
          "--no-progress"])
    assert (tmp_path / "m.zip").is_file()
    main(["evaluate", str(tmp_path / "m"), "--episodes", "2", "--json", ""])
    assert "lba_reachable_robot" in capsys.readouterr().out
