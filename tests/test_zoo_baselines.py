"""The baselines through rl-zoo3: `python -m sb3_decairl.zoo train --algo ma_airl|dec_gail|co_gail|bc|supersuit_ppo ...`
(every trainer the registry offers the zoo besides DecAIRL, which tests/test_zoo.py covers)."""

import pathlib

import pytest

pytest.importorskip("rl_zoo3")

from sb3_decairl import registry  # noqa: E402
from sb3_decairl.algorithms import algorithm_class, load_trainer  # noqa: E402
from sb3_decairl.tasks import record_onion_demos  # noqa: E402
from sb3_decairl.zoo import ZOO_SAMPLERS, main, register_zoo_algos  # noqa: E402

CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "zoo_configs"
ONION = "sb3_decairl/OnionSorting-v0"
BASELINES = tuple(a.key for a in registry.zoo_algorithms() if a.is_trainer and a.key != "dec_airl")
#: small settings per baseline (their own argument names)
SMALL = {
    "ma_airl": ["n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
    "dec_gail": ["n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
    "co_gail": ["n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64", "bc_epochs:1"],
    "bc": ["bc_batch_size:64"],
    "supersuit_ppo": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
}


def test_the_baselines_are_zoo_algorithms():
    import rl_zoo3

    register_zoo_algos()
    for key in BASELINES:
        assert rl_zoo3.ALGOS[key] is algorithm_class(key)


@pytest.mark.parametrize("algo", BASELINES)
def test_zoo_trains_each_baseline_on_the_onion_line(algo, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    main(["train", "--algo", algo, "--env", ONION, "--conf-file", str(CONFIGS / f"{algo}.yml"),
          "-n", "256", "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", *SMALL[algo]])
    found = sorted((tmp_path / "logs").glob(f"{algo}/*/*.zip"))
    assert found, f"no model saved under {tmp_path / 'logs' / algo}"
    trainer = load_trainer(found[0])
    assert type(trainer) is algorithm_class(algo)
    assert trainer.num_timesteps >= 256
    actions, _ = trainer.predict(record_onion_demos(n_pairs=10, seed=1).obs, deterministic=True)
    assert actions.shape == (10, 2)


def test_optimize_is_refused_for_a_baseline_without_search_space(tmp_path):
    assert "ma_airl" not in ZOO_SAMPLERS
    with pytest.raises(SystemExit, match="no hyperparameter search space for --algo ma_airl"):
        main(["train", "--algo", "ma_airl", "--env", ONION, "-optimize", "-f", str(tmp_path)])
