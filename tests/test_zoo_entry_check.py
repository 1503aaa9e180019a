"""benchmarks/zoo_entry_check.py: a study's trial and the zoo_configs entry, trained side by side by the zoo."""

import json
import pathlib

import pytest

pytest.importorskip("rl_zoo3")
pytest.importorskip("optuna")

from sb3_decairl.zoo_samplers import reset_search_space  # noqa: E402


@pytest.fixture()
def scripts():
    import benchmarks.zoo_entry_check
    import benchmarks.zoo_sweep

    yield benchmarks.zoo_sweep, benchmarks.zoo_entry_check
    reset_search_space()


@pytest.mark.slow
def test_trial_and_entry_trained_side_by_side_on_the_onion_line(scripts, tmp_path):
    zoo_sweep, check = scripts
    if not check.zoo_loads_trials():
        pytest.skip("this rl-zoo3 has no train --trial-id")
    zoo_sweep.main(["--algo", "dec_ppo", "--domain", "onion", "--n-trials", "2", "--timesteps", "128",
                    "--n-evaluations", "2", "--eval-episodes", "1", "--n-envs", "2", "--pruner", "none",
                    "--output-dir", str(tmp_path), "--log-folder", str(tmp_path / "sweep_logs"),
                    "--search-space", "n_steps:[16]", "batch_size:[32]", "n_epochs:[1]", "net_arch:['64']"])
    with pytest.raises(ValueError, match="trial 0"):
        check.main(["--algo", "dec_ppo", "--domain", "onion", "--trial", "0", "--seeds", "0",
                    "--output-dir", str(tmp_path), "--log-folder", str(tmp_path / "logs")])
    args = ["--algo", "dec_ppo", "--domain", "onion", "--trial", "1", "--seeds", "0", "--workers", "2",
            "--output-dir", str(tmp_path), "--log-folder", str(tmp_path / "logs")]
    result = check.main(args)
    assert set(result["arms"]) == {"zoo_configs entry", "trial 1"}
    runs_file = tmp_path / "zoo_entry_check_dec_ppo_onion_runs.jsonl"
    runs = [json.loads(line) for line in runs_file.read_text().splitlines()]
    assert sorted(r["arm"] for r in runs) == ["trial 1", "zoo_configs entry"]
    for run in runs:  # the figure is the evaluation at the end of the study's budget
        assert run["final_step"] >= 128 and run["final"] == run["mean_reward"][-1]
    # the trial's arm trained with the trial's parameters, the entry's with the entry's (zoo_configs/dec_ppo.yml)
    import optuna

    study = optuna.load_study(study_name="dec_ppo_onion", storage=f"sqlite:///{tmp_path / 'zoo_sweep_dec_ppo_onion.db'}")
    trial_lr = study.trials[1].params["learning_rate"]
    configs = {arm: next((tmp_path / "logs" / f"{arm}_seed0").rglob("config.yml")).read_text()
               for arm in ("trial 1", "zoo_configs entry")}
    assert repr(trial_lr)[:8] in configs["trial 1"] and "0.001" in configs["zoo_configs entry"]
    assert repr(trial_lr)[:8] not in configs["zoo_configs entry"]
    used = {arm: result["arms"][arm]["hyperparams"] for arm in result["arms"]}  # and the results say so
    assert used["trial 1"]["learning_rate"] == pytest.approx(trial_lr) and used["zoo_configs entry"]["learning_rate"] == 0.001
    assert used["trial 1"]["policy_kwargs"]["net_arch"] == {"pi": [64], "vf": [64]}
    assert used["trial 1"]["n_envs"] == used["zoo_configs entry"]["n_envs"] == 2  # the study's --n-envs, both arms
    assert used["trial 1"]["n_timesteps"] == 128  # the budget trained, not the YAML's
    # another entry is refused before anything trains (the runs file holds one comparison)
    other = tmp_path / "other.yml"
    other.write_text(pathlib.Path(check.ROOT / "zoo_configs" / "dec_ppo.yml").read_text().replace(
        "learning_rate: !!float 1e-3", "learning_rate: !!float 2e-3"))
    with pytest.raises(ValueError, match="another entry"):
        check.main([*args, "--conf-file", str(other)])
    # restarted, nothing runs again; --report rewrites the files from the runs
    check.main(args)
    assert len(runs_file.read_text().splitlines()) == 2
    (tmp_path / "zoo_entry_check_dec_ppo_onion.png").unlink()
    reported = check.main([*args, "--report"])
    assert reported["arms"] == result["arms"]
    assert pathlib.Path(tmp_path / "zoo_entry_check_dec_ppo_onion.png").stat().st_size > 0


def _run(arm, seed, final, **hyperparams):
    return {"arm": arm, "seed": seed, "trial": None, "timesteps": 100, "final": final, "steps": [100],
            "mean_reward": [final], "hyperparams": {"n_timesteps": 2e6, "use_sde": False, **hyperparams}}


def test_an_arm_whose_seeds_trained_with_other_settings_is_not_reported(scripts):
    _, check = scripts
    same = [_run("entry", 2, 1.0, learning_rate=1e-4, sde_sample_freq=4), _run("entry", 1, 3.0, learning_rate=1e-4)]
    summary = check.summarize(same)["entry"]  # the YAML budget and an unused sde_sample_freq do not count
    assert summary["seeds"] == [1, 2] and summary["final_mean_reward"] == [3.0, 1.0] and summary["worst"] == 1.0
    assert summary["hyperparams"]["n_timesteps"] == 100
    with pytest.raises(ValueError, match=r"seed 2 .*\['learning_rate'\]"):
        check.summarize([_run("entry", 1, 3.0, learning_rate=1e-4), _run("entry", 2, 1.0, learning_rate=3e-4)])


def test_zoo_config_reader_builds_no_python_object(scripts, tmp_path):
    _, check = scripts
    path = tmp_path / "config.yml"
    path.write_text("!!python/object/apply:collections.OrderedDict\n- - - reward_hid_sizes\n    - !!python/tuple [64, 64]\n"
                    "  - - policy_kwargs\n    - activation_fn: !!python/name:torch.nn.modules.activation.Tanh ''\n")
    assert check.read_zoo_config(path) == {"reward_hid_sizes": [64, 64],
                                           "policy_kwargs": {"activation_fn": "torch.nn.modules.activation.Tanh"}}
    path.write_text("!!python/object/apply:os.system ['true']\n")
    with pytest.raises(ValueError, match="Python object"):
        check.read_zoo_config(path)
