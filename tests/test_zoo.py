"""The rl-zoo3 route: `python -m sb3_decairl.zoo train --algo dec_ppo|dec_airl ...` trains and saves a model."""

import pathlib

import pytest

pytest.importorskip("rl_zoo3")

from sb3_decairl import DecAIRL, DecPPO  # noqa: E402
from sb3_decairl.tasks import record_onion_demos  # noqa: E402
from sb3_decairl.zoo import main, register_zoo_algos  # noqa: E402

CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "zoo_configs"


def test_algorithms_are_registered():
    import rl_zoo3
    import rl_zoo3.exp_manager

    register_zoo_algos()
    assert rl_zoo3.ALGOS["dec_ppo"] is DecPPO
    assert rl_zoo3.exp_manager.ALGOS["dec_airl"] is DecAIRL


def _saved_model(log_dir: pathlib.Path, algo: str) -> pathlib.Path:
    found = sorted(log_dir.glob(f"{algo}/*/*.zip"))
    assert found, f"no model saved under {log_dir / algo}"
    return found[0]


def test_zoo_trains_dec_ppo_on_the_onion_line(tmp_path):
    main(["train", "--algo", "dec_ppo", "--env", "sb3_decairl/OnionSorting-v0", "--conf-file", str(CONFIGS / "dec_ppo.yml"),
          "-n", "512", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0",
          "-params", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"])
    model = DecPPO.load(_saved_model(tmp_path, "dec_ppo"))
    assert model.agent_layout.agents == ["robot", "human"]


def test_zoo_trains_dec_airl_on_the_onion_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    main(["train", "--algo", "dec_airl", "--env", "sb3_decairl/OnionSorting-v0", "--conf-file", str(CONFIGS / "dec_airl.yml"),
          "-n", "512", "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1", "demo_batch_size:64"])
    trainer = DecAIRL.load(_saved_model(tmp_path / "logs", "dec_airl"))
    assert trainer.num_timesteps >= 512
