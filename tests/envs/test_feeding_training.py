"""The feeding expert's training config (``zoo_configs/dec_ppo.yml``) and ``benchmarks/train_feeding_expert.py``."""

import json
from pathlib import Path

import pytest
import torch
import yaml
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "zoo_configs" / "dec_ppo.yml"

RESULTS = ROOT / "benchmarks" / "results"

#: trial 12 of the dec_ppo feeding study (benchmarks/results/zoo_sweep_dec_ppo_feeding.*), as the YAML writes it
EXPECTED = {
    "normalize": True,
    "n_envs": 8,
    "n_steps": 512,
    "batch_size": 1024,
    "gamma": 0.95,
    "gae_lambda": 0.99,
    "n_epochs": 10,
    "ent_coef": 0.0011019400512470845,
    "learning_rate": 1.2579525957660714e-4,
    "clip_range": 0.2,
    "use_sde": False,
    "max_grad_norm": 0.5,
    "vf_coef": 0.5,
    "policy": "DecMlpPolicy",
    "n_timesteps": 2e5,
}
EXPECTED_POLICY_KWARGS = {
    "log_std_init": -1.2950238645723098,
    "activation_fn": torch.nn.Tanh,
    "net_arch": {"pi": [128, 128], "vf": [128, 128]},
}


@pytest.fixture(scope="module")
def script():
    import benchmarks.train_feeding_expert

    return benchmarks.train_feeding_expert


def test_yaml_is_the_study_trial_that_beat_the_old_entry_side_by_side(script):
    """The feeding entry is the study's best trial, converted as the zoo's ``--trial-id`` loads it, on the study's
    base settings, and each arm of the side-by-side check (``zoo_entry_check.py``) trained with what it stands for
    (that the trial beat the old entry there: ``python -m benchmarks.check_results``)."""
    optuna = pytest.importorskip("optuna")
    from sb3_decairl.zoo_samplers import convert_dec_ppo_params

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name="dec_ppo_feeding", storage=f"sqlite:///{RESULTS / 'zoo_sweep_dec_ppo_feeding.db'}")
    check = json.loads((RESULTS / "zoo_entry_check_dec_ppo_feeding.json").read_text())
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    best = max(complete, key=lambda t: t.value)
    assert check["trial"] == best.number
    arms = check["arms"]
    chosen, old = arms[f"trial {best.number}"], arms["zoo_configs entry"]
    with open(CONF, encoding="utf-8") as f:
        entry = yaml.safe_load(f)["sb3_decairl/Feeding-v0"]
    config = script.load_config(CONF)
    tuned = convert_dec_ppo_params(best.params, n_envs=entry["n_envs"])
    for key, value in tuned.items():
        if key == "policy_kwargs":
            assert config["policy_kwargs"] == value
        elif key != "sde_sample_freq" or entry.get("use_sde"):
            assert entry[key] == value, key
    for key in ("max_grad_norm", "vf_coef", "policy"):  # not searched: the study's base, the old entry's
        assert str(entry[key]) == study.user_attrs[key] == str(old["hyperparams"][key]), key
    # each arm trained with what it stands for: the old arm with the study's base (the entry before the study), the
    # trial's with the trial's parameters
    for key in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "use_sde", "sde_sample_freq", "ent_coef"):
        assert str(old["hyperparams"][key]) == study.user_attrs[key], key
    for key, value in tuned.items():
        if key == "policy_kwargs":
            assert chosen["hyperparams"][key]["net_arch"] == value["net_arch"]
            assert chosen["hyperparams"][key]["log_std_init"] == value["log_std_init"]
            assert chosen["hyperparams"][key]["activation_fn"].endswith(value["activation_fn"].__name__)
        elif key != "sde_sample_freq":
            assert chosen["hyperparams"][key] == value, key
    assert entry["n_timesteps"] == check["budget"]["n_timesteps"]  # the budget it was checked at
    for key, value in EXPECTED.items():  # and what the benchmark and the README state
        assert entry[key] == value, key
    assert isinstance(entry["policy_kwargs"], str)
    with open(CONF, encoding="utf-8") as f:
        table = yaml.safe_load(f)
    assert "use_sde" not in table["sb3_decairl/OnionSorting-v0"]  # discrete actions: no gSDE


def test_policy_kwargs_parser(script):
    config = script.load_config(CONF)
    assert config["policy_kwargs"] == EXPECTED_POLICY_KWARGS
    assert script.parse_policy_kwargs("dict(a=[1, -2.5], b=(True, None), c={'x': 'y'})") == {
        "a": [1, -2.5], "b": (True, None), "c": {"x": "y"}
    }
    for bad in ("__import__('os').system('true')", "dict(a=open('f'))", "nn.Linear", "[1, 2]", "dict(**x)", "lambda: 1"):
        with pytest.raises(ValueError):
            script.parse_policy_kwargs(bad)


def test_build_learn_and_save(script, tmp_path):
    config = script.load_config(CONF)
    model = script.build_model(config, n_envs=2, seed=0, vec_env_cls=DummyVecEnv, n_steps=64)
    assert type(model).__name__ == "DecPPO"
    assert isinstance(model.get_env(), VecNormalize)
    assert model.get_env().num_envs == 2
    assert model.get_vec_normalize_env().gamma == pytest.approx(0.95)
    assert not model.use_sde
    assert model.n_steps == 64 and model.batch_size == 128 and model.n_epochs == 10  # batch capped at 2 x 64
    assert model.gamma == pytest.approx(0.95) and model.gae_lambda == pytest.approx(0.99)
    assert model.ent_coef == pytest.approx(0.0011019400512470845)
    assert model.vf_coef == pytest.approx(0.5) and model.max_grad_norm == pytest.approx(0.5)
    assert model.learning_rate == pytest.approx(1.2579525957660714e-4)
    assert model.clip_range(1.0) == pytest.approx(0.2)
    params = model.policy._get_constructor_parameters()
    assert params["use_sde"] is False
    assert params["log_std_init"] == pytest.approx(-1.2950238645723098)
    assert params["activation_fn"] is torch.nn.Tanh
    assert params["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
    model.learn(128)
    assert model.num_timesteps == 128
    zip_path, vec_path = script.save_expert(model, tmp_path / "feeding_expert")
    assert zip_path == tmp_path / "feeding_expert.zip" and zip_path.is_file()
    assert vec_path == tmp_path / "feeding_expert_vecnormalize.pkl" and vec_path.is_file()
    assert not list(tmp_path.glob("*.tmp*"))
    model.get_env().close()

    from sb3_decairl.dec_ppo import DecPPO

    loaded = DecPPO.load(zip_path)
    assert not loaded.use_sde and loaded.n_epochs == 10
    stats = VecNormalize.load(str(vec_path), DummyVecEnv([lambda: model.get_env().unwrapped.envs[0]]))
    assert stats.obs_rms.mean.shape == (48,)
