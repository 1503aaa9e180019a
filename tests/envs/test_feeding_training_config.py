"""The package's feeding run: the zoo's YAML entry is generated from its settings in Python, and the public path
``DecAIRL("sb3_decairl/Feeding-v0", demos, env_kwargs=..., **FEEDING_DEC_AIRL_CONFIG)`` trains as deployed and leaves
one file that acts on raw observations."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
import torch as th
import yaml

pytest.importorskip("pybullet")

from sb3_decairl import DecAIRL  # noqa: E402
from sb3_decairl.demos import JointDemos  # noqa: E402
from sb3_decairl.common.joint_env import make_joint_vec_env  # noqa: E402
from sb3_decairl.envs.feeding import FeedingEnv, feeding_true_state  # noqa: E402
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert  # noqa: E402
from sb3_decairl import zoo_presets  # noqa: E402
from sb3_decairl.envs.feeding.training import (  # noqa: E402
    FEEDING_DEC_AIRL_CONFIG,
    FEEDING_TIMESTEPS,
    FEEDING_TRAINING_ENV_KWARGS,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
FEEDING = "sb3_decairl/Feeding-v0"


@pytest.mark.parametrize("folder", [ROOT / "zoo_configs", ROOT / "sb3_decairl" / "zoo_configs"])
def test_the_zoo_entry_is_generated_from_the_packages_feeding_run(folder):
    assert zoo_presets.stale_blocks() == []  # the committed block is what the recipe generates now
    entry = dict(yaml.safe_load((folder / "dec_airl.yml").read_text())[FEEDING])
    assert entry.pop("env_kwargs") == FEEDING_TRAINING_ENV_KWARGS
    assert entry.pop("n_timesteps") == FEEDING_TIMESTEPS
    assert (entry.pop("normalize"), entry.pop("policy"), entry.pop("demos")) == (False, "DecMlpPolicy", "feeding_demos.npz")
    # rl-zoo3 evaluates this string itself (our own file, as the zoo reads it)
    entry["policy_kwargs"] = eval(entry["policy_kwargs"], {"__builtins__": {}, "dict": dict, "nn": th.nn})
    expected = {k: list(v) if isinstance(v, tuple) else v for k, v in FEEDING_DEC_AIRL_CONFIG.items()}
    assert entry == expected


def test_the_public_path_trains_as_deployed_and_its_file_acts_on_raw_observations(tmp_path):
    clean = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    demos = JointDemos.record(clean, FeedingScriptedExpert(clean.envs), n_pairs=96, seed=0)
    small = {"n_envs": 1, "n_steps": 32, "batch_size": 32, "demo_batch_size": 32, "bc_epochs": 1,
             "actor_warmup_steps": 32}
    trainer = DecAIRL(FEEDING, demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, seed=0,
                      **{**FEEDING_DEC_AIRL_CONFIG, **small})
    assert trainer._env_state_rule is feeding_true_state and trainer.bc_done is False
    trainer.learn(64)
    vec_normalize = trainer.gen_algo.get_vec_normalize_env()
    assert trainer.bc_done and vec_normalize is not None and not vec_normalize.training
    trainer.save(tmp_path / "feeding.zip")
    assert not list(tmp_path.glob("*.pkl"))
    loaded = DecAIRL.load(tmp_path / "feeding.zip")
    raw = demos.obs[:8]
    expected = trainer.gen_algo.policy.predict(vec_normalize.normalize_obs(raw), deterministic=True)[0]
    np.testing.assert_allclose(loaded.predict(raw, deterministic=True)[0], expected, atol=1e-6)
    robot = loaded.agent_policy("robot")
    np.testing.assert_allclose(robot.predict(raw[:, :25], deterministic=True)[0], expected[:, :7], atol=1e-5)


def test_the_entry_was_kept_over_the_studys_best_trial_on_the_deployed_figures():
    """The dec_airl feeding study's best trial beat the entry only at the study's 200k steps; in the paper's deployment
    condition (the 0.1 offset) the entry at its own budget has the better median and worst seed, so the entry stays
    the package's feeding run (above)."""
    optuna = pytest.importorskip("optuna")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    results = ROOT / "benchmarks" / "results"
    study = optuna.load_study(study_name="dec_airl_feeding",
                              storage=f"sqlite:///{results / 'zoo_sweep_dec_airl_feeding.db'}")
    finished = [t for t in study.trials if t.state.name in ("COMPLETE", "PRUNED")]
    best = max((t for t in finished if t.state.name == "COMPLETE"), key=lambda t: t.value)
    check = json.loads((results / "zoo_entry_check_dec_airl_feeding.json").read_text())
    assert len(finished) >= 20 and check["trial"] == best.number
    trial_arm, entry_arm = check["arms"][f"trial {best.number}"], check["arms"]["zoo_configs entry"]
    assert trial_arm["seeds"] == entry_arm["seeds"] and len(trial_arm["seeds"]) >= 3
    assert trial_arm["median"] > entry_arm["median"]  # at 200k steps the trial wins ...

    def deployed(path: str, names: list[str]) -> list[float]:
        table = json.loads((results / path).read_text())
        return [table[name]["offset_0.1"]["mean_reward"] for name in names]

    trial_deployed = deployed("zoo_entry_check_dec_airl_feeding_deployed_trial19.json",
                              [f"trial{best.number}_s{s}" for s in trial_arm["seeds"]])
    entry_deployed = deployed("feeding_deployed_seeds.json", ["dec_airl_seed0", "dec_airl_seed1_public_path"])
    # ... deployed, the entry at the end of its own budget has the better median and the better worst seed, both over
    # the trial at 200k steps and over the trial given the entry's whole budget
    trial_at_entry_budget = deployed("zoo_entry_check_dec_airl_feeding_deployed_trial19_746k.json",
                                     [f"trial{best.number}_746k_s{s}" for s in trial_arm["seeds"][:2]])
    for trial_figures in (trial_deployed, trial_at_entry_budget):
        assert np.median(entry_deployed) > np.median(trial_figures) and min(entry_deployed) > min(trial_figures)
