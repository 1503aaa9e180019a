"""`sb3-decairl train --algo X` for every algorithm, `evaluate` on what it wrote, and options an algorithm refuses."""

from __future__ import annotations

import json

import pytest

from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer, trainer_class_of
from sb3_decairl.cli import main
from sb3_decairl.tasks import record_onion_demos


@pytest.fixture(scope="module")
def demos_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    record_onion_demos(n_pairs=600, seed=0).save(path)
    return path


# Co-GAIL (its 30 BC epochs and 50-epoch discriminator warm-up) and MA-AIRL take a minute or more each: -m slow
@pytest.mark.parametrize("algo", [pytest.param(a, marks=pytest.mark.slow) if a in ("co_gail", "ma_airl") else a
                                  for a in sorted(ALGORITHMS)])
def test_train_and_evaluate_every_algorithm(algo, demos_file, tmp_path, capsys):
    model = tmp_path / f"{algo}.zip"
    main(["train", str(demos_file), "--algo", algo, "--timesteps", "1024", "--n-envs", "4", "--output", str(model),
          "--no-progress"])
    assert trainer_class_of(model) is algorithm_class(algo)
    trainer = load_trainer(model)
    assert type(trainer) is algorithm_class(algo)
    assert trainer.num_timesteps >= 1024
    main(["evaluate", str(model), "--episodes", "4", "--json", str(tmp_path / "eval.json")])
    results = json.loads((tmp_path / "eval.json").read_text())
    assert set(results) == {"clean", "noisy"}
    # the command's figures are those of the file's policies (evaluated here directly, same seed and episodes)
    from sb3_decairl.tasks import evaluate_onion

    direct = evaluate_onion(trainer, None, n_episodes=4, eps=0.3, seed=0)
    for key in ("lba_reachable_robot", "lba_reachable_human", "adverse_combinations", "mean_reward"):
        assert results["clean"][key] == pytest.approx(direct["clean"][key]), key


@pytest.mark.parametrize(("algo", "option"), [("co_gail", "--gen-reward"), ("bc", "--gen-reward"), ("bc", "--actor-obs"), ("ma_airl", "--actor-obs"),
                                              ("co_gail", "--actor-obs"), ("supersuit_ppo", "--actor-obs"),
                                              ("dec_gail", "--gen-reward")])
def test_options_an_algorithm_has_no_use_for_are_refused_before_any_work(algo, option, demos_file, tmp_path, capsys):
    value = "airl" if option == "--gen-reward" else "global"
    with pytest.raises(SystemExit) as info:
        main(["train", str(demos_file), "--algo", algo, option, value, "--output", str(tmp_path / "m.zip")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and option in err and algo in err
    assert not (tmp_path / "m.zip").exists()


def test_a_file_of_one_trainer_is_refused_by_another(demos_file, tmp_path):
    from sb3_decairl import DecAIRL

    main(["train", str(demos_file), "--algo", "ma_airl", "--timesteps", "256", "--n-envs", "2", "--output",
          str(tmp_path / "ma.zip"), "--no-progress"])
    with pytest.raises(ValueError, match="holds a MAAIRL trainer"):
        DecAIRL.load(tmp_path / "ma.zip")
    with pytest.raises(ValueError, match="unknown algorithm"):
        algorithm_class("ppo")
    (tmp_path / "not_a_model.zip").write_bytes(b"PK\x05\x06" + bytes(18))
    with pytest.raises(ValueError, match="not a file written by a trainer"):
        trainer_class_of(tmp_path / "not_a_model.zip")
