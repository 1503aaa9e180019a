"""benchmarks/zoo_sweep.py: a (tiny) 2-trial sweep exports the study to CSV and plots the best trial's curve."""

import json
import pathlib

import pytest

pytest.importorskip("rl_zoo3")
optuna = pytest.importorskip("optuna")
pd = pytest.importorskip("pandas")

from sb3_decairl.zoo_samplers import reset_search_space  # noqa: E402



@pytest.fixture()
def zoo_sweep():
    import benchmarks.zoo_sweep

    yield benchmarks.zoo_sweep
    reset_search_space()


def test_two_trial_dec_airl_sweep_on_the_onion_line(zoo_sweep, tmp_path):
    result = zoo_sweep.main(["--algo", "dec_airl", "--domain", "onion", "--n-trials", "2", "--timesteps", "128",
                             "--n-evaluations", "2", "--eval-episodes", "1", "--n-envs", "2", "--demo-pairs", "300",
                             "--pruner", "none", "--output-dir", str(tmp_path), "--log-folder", str(tmp_path / "logs"), "--search-space", "n_steps:[16]",
                             "batch_size:[32]", "n_epochs:[1]", "net_arch:['64']", "demo_batch_size:[64]",
                             "reward_hid_sizes:['64']"])
    stem = tmp_path / "zoo_sweep_dec_airl_onion"
    table = pd.read_csv(f"{stem}.csv")
    assert len(table) == 2 and set(table["state"]) == {"COMPLETE"}
    assert {"params_disc_lr", "params_gen_reward", "params_learning_rate"} <= set(table.columns)
    assert pathlib.Path(f"{stem}_best.png").stat().st_size > 0
    assert (tmp_path / "zoo_sweep_onion_demos.npz").exists()
    saved = json.loads(pathlib.Path(f"{stem}.json").read_text())
    study = optuna.load_study(study_name="dec_airl_onion", storage=f"sqlite:///{stem}.db")
    assert saved["best"]["value"] == pytest.approx(study.best_value) == pytest.approx(table["value"].max())
    assert saved["best"]["params"] == study.best_params
    # the study keeps no path of this machine (rl-zoo3 2.9 stores the demos path there; 2.2.1 does not)
    assert not pathlib.Path(study.user_attrs.get("demos", "")).is_absolute()
    assert saved["best"]["curve"]["steps"] == [64, 128]  # evaluations every 128 / 2 env steps
    assert saved["trials"] == {"COMPLETE": 2} and result["env_id"] == "sb3_decairl/OnionSorting-v0"
    assert saved["storage"].startswith("sqlite:///") and saved["files"]["png"].endswith("_best.png")
    # resumed, the study draws new trials rather than the first run's again (its sampler seeded anew)
    zoo_sweep.main(["--algo", "dec_airl", "--domain", "onion", "--n-trials", "1", "--timesteps", "128",
                    "--n-evaluations", "2", "--eval-episodes", "1", "--n-envs", "2", "--pruner", "none",
                    "--output-dir", str(tmp_path), "--log-folder", str(tmp_path / "logs"), "--search-space", "n_steps:[16]",
                    "batch_size:[32]", "n_epochs:[1]", "net_arch:['64']", "demo_batch_size:[64]", "reward_hid_sizes:['64']"])
    resumed = pd.read_csv(f"{stem}.csv")
    assert len(resumed) == 3 and resumed["params_learning_rate"].nunique() == 3
    assert json.loads(pathlib.Path(f"{stem}.json").read_text())["budget"]["seed_this_run"] == 2
    # a stopped sweep is reported as it stands: no new trial, the files rewritten from the study, its budget the
    # study's own (not the command line's defaults)
    pathlib.Path(f"{stem}.csv").unlink()
    sweep_seconds = json.loads(pathlib.Path(f"{stem}.json").read_text())["timings"]["sweep_s"]
    reported = zoo_sweep.main(["--algo", "dec_airl", "--domain", "onion", "--output-dir", str(tmp_path), "--report"])
    assert len(pd.read_csv(f"{stem}.csv")) == 3 and reported["trials"] == {"COMPLETE": 3}
    budget = reported["budget"]
    assert budget["n_trials_this_run"] == 0 and budget["seed_this_run"] is None
    assert (budget["timesteps_per_trial"], budget["n_evaluations"], budget["eval_episodes"], budget["pruner"]) == (128, 2, 1, "none")
    assert budget["search_space_overrides"][0] == "n_steps:[16]"
    assert reported["timings"]["sweep_s"] == sweep_seconds  # the sweep's time is kept
    # nothing to report: a clear error, and no empty database left behind
    with pytest.raises(ValueError, match="no sweep database"):
        zoo_sweep.main(["--algo", "dec_ppo", "--domain", "onion", "--output-dir", str(tmp_path), "--report"])
    assert not (tmp_path / "zoo_sweep_dec_ppo_onion.db").exists()
    with pytest.raises(ValueError, match="no study 'elsewhere'"):
        zoo_sweep.main(["--algo", "dec_airl", "--domain", "onion", "--output-dir", str(tmp_path), "--report",
                        "--study-name", "elsewhere"])


def test_bad_budgets_are_refused(zoo_sweep):
    with pytest.raises(ValueError, match="--n-trials must be >= 1"):
        zoo_sweep.parse_args(["--n-trials", "0"])
    with pytest.raises(ValueError, match="cannot exceed --timesteps"):
        zoo_sweep.parse_args(["--timesteps", "4", "--n-evaluations", "8"])
    with pytest.raises(ValueError, match="domain must be one of"):
        zoo_sweep.record_demos("kitchen", 10, pathlib.Path("x.npz"))


def test_the_title_counts_cut_trials_apart(zoo_sweep):
    states = ["COMPLETE"] * 16 + ["PRUNED"] * 4 + ["FAIL"]
    assert zoo_sweep.trial_counts(states) == "20 trials (4 pruned), 1 failed or cut not drawn"
    assert zoo_sweep.trial_counts(["COMPLETE", "PRUNED"]) == "2 trials (1 pruned)"
