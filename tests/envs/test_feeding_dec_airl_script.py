"""``benchmarks/train_feeding_dec_airl.py``: demos, BC warm start, checkpoints, resume and evaluation loading."""

import json

import numpy as np
import pytest
import torch as th


@pytest.fixture(scope="module")
def script():
    import benchmarks.train_feeding_dec_airl

    return benchmarks.train_feeding_dec_airl


def test_record_bc_checkpoint_resume_and_evaluation_loading(script, tmp_path):
    out = tmp_path / "run"
    common = ["--demos", str(tmp_path / "demos.npz"), "--demo-pairs", "300", "--record-envs", "2", "--bc-epochs", "2",
              "--n-envs", "2", "--checkpoint-freq", "256", "--output", str(out), "--minutes", "0"]
    info = script.main([*common, "--timesteps", "512", "--actor-warmup-steps", "512", "--freeze-obs-stats"])
    assert info["timesteps_reached"] == 512 and len(info["bc_losses"]) == 2
    for name in ("run.zip", "run_bc.zip", "run_checkpoint.zip", "run_checkpoint_512.zip"):
        assert (tmp_path / name).is_file(), name
    assert not list(tmp_path.glob("*.tmp*")) and not list(tmp_path.glob("*.pkl"))  # nothing pickled beside them
    # the actors were frozen for the whole (warm-up) run: they are still the behaviour-cloned ones
    bc = script.load_for_evaluation(tmp_path / "run_bc.zip")
    final = script.load_for_evaluation(tmp_path / "run.zip")
    # the observation statistics travel in the trainer's own file: it acts on raw observations without the pickle
    assert final.gen_algo.file_obs_normalization is not None and bc.gen_algo.file_obs_normalization is not None
    raw = np.load(tmp_path / "demos.npz")["obs"][:16].astype(np.float32)
    np.testing.assert_allclose(final.predict(raw, deterministic=True)[0], bc.predict(raw, deterministic=True)[0], atol=1e-6)
    # the critic did learn in the warm-up
    critic_bc = dict(bc.policy.named_parameters())["value_net.weight"]
    critic_final = dict(final.policy.named_parameters())["value_net.weight"]
    assert not th.equal(critic_bc, critic_final)

    info = script.main([*common, "--timesteps", "1024", "--resume"])
    assert info["timesteps_reached"] == 1024
    assert json.loads((tmp_path / "run.json").read_text())["timesteps_reached"] == 1024


def test_a_file_without_its_observation_statistics_is_refused_for_evaluation(script):
    from benchmarks.repo_paths import ROOT

    with pytest.raises(ValueError, match="holds no observation statistics"):
        script.load_for_evaluation(ROOT / "benchmarks" / "results" / "feeding_dec_airl.zip")
