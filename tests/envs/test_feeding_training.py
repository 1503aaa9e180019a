"""The feeding expert's training config (``zoo_configs/dec_ppo.yml``) and ``benchmarks/train_feeding_expert.py``."""

from pathlib import Path

import pytest
import torch
import yaml
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "zoo_configs" / "dec_ppo.yml"

#: rl-baselines3-zoo's gSDE PPO PyBullet settings (HalfCheetahBulletEnv-v0, "&pybullet-defaults") with the
#: update sized for 2 cores (8 envs, batch 512, 5 epochs, lr 1e-4; see the YAML's comment)
EXPECTED = {
    "normalize": True,
    "n_envs": 8,
    "n_steps": 512,
    "batch_size": 512,
    "gamma": 0.99,
    "gae_lambda": 0.9,
    "n_epochs": 5,
    "ent_coef": 0.0,
    "learning_rate": 1e-4,
    "clip_range": 0.4,
    "use_sde": True,
    "sde_sample_freq": 4,
    "max_grad_norm": 0.5,
    "vf_coef": 0.5,
    "policy": "DecMlpPolicy",
    "n_timesteps": 2e6,
}
EXPECTED_POLICY_KWARGS = {
    "log_std_init": -2,
    "ortho_init": False,
    "activation_fn": torch.nn.ReLU,
    "net_arch": {"pi": [256, 256], "vf": [256, 256]},
}


@pytest.fixture(scope="module")
def script(benchmark_script):
    return benchmark_script("train_feeding_expert")


#: where the feeding entry departs from rl-zoo3's pybullet gSDE entry, and why (2 cores: fewer envs, larger, fewer
#: epochs per update at a higher rate); everything else must be the zoo's
DEPARTURES = {"n_envs": (8, 16), "batch_size": (512, 128), "n_epochs": (5, 20), "learning_rate": (1e-4, 3e-5),
              "policy": ("DecMlpPolicy", "MlpPolicy")}


def test_yaml_is_the_zoos_pybullet_entry_but_for_the_documented_departures(script):
    """Against rl-zoo3's own ``hyperparams/ppo.yml`` (HalfCheetahBulletEnv-v0, ``&pybullet-defaults``) as installed."""
    rl_zoo3 = pytest.importorskip("rl_zoo3")
    zoo = yaml.load((Path(rl_zoo3.__file__).parent / "hyperparams" / "ppo.yml").read_text(), Loader=yaml.SafeLoader)
    theirs = zoo["HalfCheetahBulletEnv-v0"]
    with open(CONF, encoding="utf-8") as f:
        table = yaml.safe_load(f)
    entry = table["sb3_decairl/Feeding-v0"]
    assert set(entry) == set(theirs)
    for key, value in entry.items():
        if key == "policy_kwargs":
            continue
        expected = DEPARTURES[key][1] if key in DEPARTURES else value
        assert theirs[key] == expected, (key, theirs[key])
        if key in DEPARTURES:
            assert value == DEPARTURES[key][0], key
    zoo_kwargs = script.parse_policy_kwargs(" ".join(theirs["policy_kwargs"].split()))
    assert script.load_config(CONF)["policy_kwargs"] == {**zoo_kwargs, "activation_fn": torch.nn.ReLU}
    for key, value in EXPECTED.items():  # and what the benchmark and the README state
        assert entry[key] == value, key
    assert isinstance(entry["policy_kwargs"], str)
    assert "sb3_decairl/OnionSorting-v0" in table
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
    assert model.get_vec_normalize_env().gamma == pytest.approx(0.99)
    assert model.use_sde and model.sde_sample_freq == 4
    assert model.n_steps == 64 and model.batch_size == 128 and model.n_epochs == 5  # batch capped at 2 x 64
    assert model.gamma == pytest.approx(0.99) and model.gae_lambda == pytest.approx(0.9)
    assert model.ent_coef == 0.0 and model.vf_coef == pytest.approx(0.5) and model.max_grad_norm == pytest.approx(0.5)
    assert model.learning_rate == pytest.approx(1e-4)
    assert model.clip_range(1.0) == pytest.approx(0.4)
    params = model.policy._get_constructor_parameters()
    assert params["use_sde"] is True
    assert params["log_std_init"] == -2 and params["ortho_init"] is False
    assert params["activation_fn"] is torch.nn.ReLU
    assert params["net_arch"] == {"pi": [256, 256], "vf": [256, 256]}
    model.learn(128)
    assert model.num_timesteps == 128
    zip_path, vec_path = script.save_expert(model, tmp_path / "feeding_expert")
    assert zip_path == tmp_path / "feeding_expert.zip" and zip_path.is_file()
    assert vec_path == tmp_path / "feeding_expert_vecnormalize.pkl" and vec_path.is_file()
    assert not list(tmp_path.glob("*.tmp*"))
    model.get_env().close()

    from sb3_decairl.dec_ppo import DecPPO

    loaded = DecPPO.load(zip_path)
    assert loaded.use_sde and loaded.n_epochs == 5
    stats = VecNormalize.load(str(vec_path), DummyVecEnv([lambda: model.get_env().unwrapped.envs[0]]))
    assert stats.obs_rms.mean.shape == (48,)
