"""Every model file's settings are checked against their format's schema before anything is built: each hostile value
of each kind of field is refused with a ValueError naming the file, the member and the field; what the trainers
write, files of earlier versions (fields missing that the loaders default) and the committed models pass; the class
table holds only the classes the package saves."""

from __future__ import annotations

import copy
import json
import pathlib
import zipfile

import pytest
import torch as th

import sb3_decairl.baselines  # noqa: F401  (registers the baselines' classes)
from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer
from sb3_decairl.persistence.classes import allowed_class_names
from sb3_decairl.persistence.values import value_from_json, value_to_json
from sb3_decairl.persistence.schema import SCHEMAS, check_model_config
from sb3_decairl.dec_ppo import LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

RESULTS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "results"
COMMITTED = sorted(p.name for p in RESULTS.glob("*.zip") if p.name != "feeding_expert.zip")  # that one is SB3's
KINDS = sorted(ALGORITHMS) + ["local_policy"]


def _member(path: pathlib.Path) -> str:
    """The settings member of a model file (each format has one JSON member)."""
    with zipfile.ZipFile(path) as archive:
        return next(n for n in archive.namelist() if n.endswith(".json"))


def _config(path: pathlib.Path, member: str) -> dict:
    with zipfile.ZipFile(path) as archive:
        return json.loads(archive.read(member))


def _set(config: dict, field: str, value) -> dict:
    """A copy of ``config`` with the dotted ``field`` set to ``value`` (``...`` deletes it)."""
    edited = copy.deepcopy(config)
    *parents, last = field.split(".")
    node = edited
    for key in parents:
        node = node[key]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return edited


def _rewrite(path: pathlib.Path, member: str, config: dict, target: pathlib.Path) -> pathlib.Path:
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as out:
        for info in source.infolist():
            out.writestr(info.filename, json.dumps(config) if info.filename == member else source.read(info))
    return target


@pytest.mark.parametrize("kind", KINDS)
def test_what_each_trainer_writes_passes_its_schema(kind, saved):
    member = _member(saved[kind])
    config = _config(saved[kind], member)
    assert config["format"] in SCHEMAS
    check_model_config(config, str(saved[kind]), member)  # raises on any field the schema does not allow


# kind, field, hostile value, words of the message: one line per class of field
HOSTILE = [
    ("dec_airl", "generator.counters.num_timesteps", -1000, "must be an int in [0, 4611686018427387904], got -1000"),
    ("dec_airl", "generator.counters.num_timesteps", 1.5, "must be an int in [0, 4611686018427387904]"),
    ("dec_airl", "generator.counters._n_updates", True, "must be an int in [0, 4611686018427387904], got True"),
    # counts that would cost time rather than memory are bounded too
    ("dec_airl", "generator.counters.num_timesteps", 10**40, "must be an int in [0, 4611686018427387904], got 1"),
    ("dec_airl", "generator.hyperparameters.n_epochs", 10**12, "must be an int in [1, 1000000], got 1000000000000"),
    ("dec_airl", "n_disc_updates_per_round", 10**12, "must be an int in [0, 1000000], got 1000000000000"),
    ("dec_airl", "bc_epochs", 10**12, "must be an int in [0, 1000000], got 1000000000000"),
    ("dec_airl", "generator.counters._current_progress_remaining", "half", "must be a finite number"),
    ("dec_airl", "bc_done", "no", "must be true or false, got 'no'"),
    ("co_gail", "bc_done", 1, "must be true or false"),
    ("dec_airl", "normalize_gen_reward", "false", "must be true or false"),
    ("local_policy", "config.use_sde", "yes", "must be true or false"),
    ("dec_airl", "disc_lr", -1e-3, "must be a finite number >= 0"),
    ("dec_airl", "disc_lr", float("nan"), "must be a finite number >= 0"),
    ("dec_airl", "bc_lr", float("inf"), "must be a finite number >= 0"),
    ("supersuit_ppo", "disc_lr", "0.001", "must be a finite number >= 0"),
    ("dec_airl", "generator.hyperparameters.learning_rate", -3e-4, "learning_rate"),
    ("co_gail", "generator.hyperparameters.learning_rate", {"__schedule__": [3e-4, -1.0]}, "learning_rate"),
    ("dec_airl", "warmup_learning_rate", -1, "must be null or a finite number >= 0"),
    ("dec_airl", "seed", "0", "must be null or an int in [0, 4294967295]"),
    ("dec_airl", "seed", -1, "must be null or an int"),
    ("co_gail", "seed", 2**40, "must be null or an int"),
    ("dec_airl", "generator.hyperparameters.seed", 0.5, "must be null or an int"),
    ("dec_airl", "demo_batch_size", 0, "must be an int in [1, 4194304], got 0"),
    ("dec_airl", "generator.hyperparameters.batch_size", 0, "must be an int in [1, 4194304]"),
    ("co_gail", "bc_batch_size", -5, "must be an int in [1, 4194304]"),
    ("supersuit_ppo", "n_envs", 0, "must be an int in [1, 1024]"),
    ("dec_airl", "reward_net.gamma", 1.5, "must be a finite number in [0, 1], got 1.5"),
    ("dec_airl", "generator.hyperparameters.gamma", -0.1, "must be a finite number in [0, 1]"),
    ("dec_airl", "generator.hyperparameters.gae_lambda", 2, "must be a finite number in [0, 1]"),
    ("dec_airl", "reward_net.hid_sizes", [64, 0], "field 'reward_net.hid_sizes[1]' must be an int in [1, 16384]"),
    ("dec_airl", "reward_net.hid_sizes", [64, "64"], "reward_net.hid_sizes[1]"),
    ("dec_airl", "reward_net.hid_sizes", "64", "must be a list"),
    ("dec_airl", "reward_net.potential_hid_sizes", [10**7], "must be an int in [1, 16384]"),
    ("co_gail", "discriminator.hid_sizes", [-1], "discriminator.hid_sizes[0]"),
    ("supersuit_ppo", "reward_hid_sizes", [1.5], "reward_hid_sizes[0]"),
    ("local_policy", "config.pi_arch", [64, 0], "config.pi_arch[1]"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.net_arch", {"pi": [64], "vf": [0]}, "net_arch"),
    ("dec_airl", "reward_net.activation", "Identity", "must be one of ['relu', 'tanh', 'elu', 'leaky_relu', 'silu']"),
    ("co_gail", "discriminator.activation", "softmax", "must be one of"),
    ("local_policy", "config.activation_fn", "Identity", "must be one of ['Tanh', 'ReLU', 'ELU', 'LeakyReLU', 'SiLU']"),
    ("local_policy", "config.activation_fn", "Module", "config.activation_fn"),
    ("dec_airl", "gen_reward", "gail", "must be one of ['airl', 'softplus', 'shaped'], got 'gail'"),
    ("supersuit_ppo", "gen_reward", None, "must be one of"),
    ("local_policy", "config.actor_obs", "everything", "must be one of ['local', 'global']"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.activation_fn", {"__class__": "torch.nn.Identity"},
     "name one of the activation classes ['torch.nn.ELU', 'torch.nn.LeakyReLU', 'torch.nn.ReLU'"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.optimizer_class", {"__class__": "torch.optim.LBFGS"},
     "name one of the optimizer classes ['torch.optim.Adam']"),
    ("dec_airl", "generator.policy_class", {"__class__": "torch.nn.ReLU"}, "name one of the policy classes"),
    ("dec_airl", "generator.hyperparameters.rollout_buffer_class", {"__class__": "os.system"}, "rollout_buffer classes"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.features_extractor_class",
     {"__class__": "stable_baselines3.common.torch_layers.NatureCNN"}, "features_extractor classes"),
    ("dec_airl", "generator.observation_space", {"type": "Tuple", "spaces": []}, "a Box, Discrete or MultiDiscrete"),
    ("dec_airl", "gen_reward_stats.var", -1.0, "must be a finite number >= 0"),
    ("dec_airl", "reward_net", ..., "field 'reward_net' is missing"),
    ("dec_airl", "generator.counters.num_timesteps", ..., "field 'generator.counters.num_timesteps' is missing"),
    ("dec_airl", "generator.counters.evil", 1, "generator.counters"),
    ("local_policy", "config.evil", 1, "config"),
    ("dec_gail", "grad_penalty", -1, "must be a finite number >= 0, got -1"),
    ("dec_gail", "grad_penalty", ..., "field 'grad_penalty' is missing"),
    ("dec_gail", "gen_reward", "airl", "must be one of ['softplus'], got 'airl'"),
    ("dec_gail", "reward_net.evil", 1, "reward_net"),
    ("dec_gail", "reward_net.hid_sizes", [0], "reward_net.hid_sizes[0]"),
    ("dec_gail", "bc_coef", ..., "field 'bc_coef' is missing"),  # a format of its own: no earlier files to default
]


@pytest.mark.parametrize("kind, field, value, words", HOSTILE, ids=[f"{k}:{f}={v!r}"[:60] for k, f, v, _ in HOSTILE])
def test_a_hostile_value_is_refused_naming_the_file_member_and_field(kind, field, value, words, saved):
    member = _member(saved[kind])
    config = _set(_config(saved[kind], member), field, value)
    with pytest.raises(ValueError) as info:
        check_model_config(config, "m.zip", member)
    message = str(info.value)
    assert message.startswith(f"'m.zip': member {member!r}: field ")
    named = field.rsplit(".", 1)[0] if field.endswith(".evil") else field  # an unknown key: its object is named
    assert f"'{named}" in message and words in message, message


def test_the_issues_example_message_is_the_one_given():
    config = {"format": "sb3_decairl.DecAIRL/2"}
    with pytest.raises(ValueError, match="'m.zip': member 'dec_airl.json': field 'demo_batch_size' is missing"):
        check_model_config(config, "m.zip", "dec_airl.json")


def test_the_rollout_must_have_more_than_one_step_with_normalized_advantages(saved):
    config = _config(saved["dec_airl"], "dec_airl.json")
    config = _set(_set(config, "generator.n_envs", 1), "generator.hyperparameters.n_steps", 1)
    with pytest.raises(ValueError, match="field 'generator.hyperparameters.n_steps' times n_envs must be > 1"):
        check_model_config(config, "m.zip", "dec_airl.json")


@pytest.mark.parametrize("kind", ["dec_airl", "dec_gail", "co_gail", "supersuit_ppo", "local_policy"])
def test_unknown_top_level_keys_are_refused_by_name(kind, saved):
    member = _member(saved[kind])
    config = {**_config(saved[kind], member), "evil": 1, "also_evil": None}
    with pytest.raises(ValueError, match=r"top-level key\(s\) \['also_evil', 'evil'\] are not fields") as info:
        check_model_config(config, "m.zip", member)
    assert "'m.zip': member" in str(info.value)


def test_fields_earlier_versions_lack_stay_optional(saved):
    """The loaders default these (``config.get(name, default)``): files of earlier versions, like the committed
    ``feeding_dec_airl.zip``, lack them."""
    config = _config(saved["dec_airl"], "dec_airl.json")
    for field in ("algorithm", "bc_epochs", "bc_batch_size", "bc_lr", "bc_done", "freeze_obs_stats",
                  "normalize_gen_reward", "gen_reward_stats", "actor_warmup_steps", "warmup_learning_rate",
                  "obs_normalization", "generator.ep_info_buffer"):
        config = _set(config, field, ...)
    check_model_config(config, "m.zip", "dec_airl.json")
    assert "bc_done" not in config and "ep_info_buffer" not in config["generator"]


def test_a_co_gail_file_with_the_earlier_decay_keeps_its_stale_constant(saved):
    """Files written before schedules were saved as schedules hold the decay's start and its last value, which can
    have run below 0 (the committed file holds -1.2e-06); the loader replaces it with the decay."""
    config = _config(saved["co_gail"], "co_gail.json")
    config = _set(_set(config, "learning_rate_decay_from", 3e-4), "generator.hyperparameters.learning_rate", -1e-6)
    check_model_config(config, "m.zip", "co_gail.json")
    with pytest.raises(ValueError, match="generator.hyperparameters.learning_rate"):
        check_model_config(_set(config, "learning_rate_decay_from", ...), "m.zip", "co_gail.json")


@pytest.mark.parametrize("kind, field, value", [
    ("dec_airl", "bc_done", "no"),
    ("ma_airl", "generator.counters.num_timesteps", -1000),
    ("co_gail", "disc_epochs", -1),
    ("supersuit_ppo", "ppo.hyperparameters.policy_kwargs.activation_fn", {"__class__": "torch.nn.Identity"}),
    ("bc", "seed", "zero"),
    ("dec_gail", "grad_penalty", "10"),
])
def test_load_refuses_before_building_and_names_the_field(kind, field, value, saved, tmp_path):
    member = _member(saved[kind])
    path = _rewrite(saved[kind], member, _set(_config(saved[kind], member), field, value), tmp_path / "m.zip")
    with pytest.raises(ValueError) as info:
        load_trainer(path)
    assert f"{str(path)!r}: member {member!r}: field {field!r}" in str(info.value)


def test_local_policy_load_checks_its_schema(saved, tmp_path):
    member = "local_policy.json"
    config = _set(_config(saved["local_policy"], member), "config.activation_fn", "Identity")
    path = _rewrite(saved["local_policy"], member, config, tmp_path / "robot.zip")
    with pytest.raises(ValueError, match=r"member 'local_policy.json': field 'config.activation_fn' must be one of"):
        LocalPolicy.load(path)
    assert LocalPolicy.load(saved["local_policy"]).agent == "robot"


def test_the_class_table_holds_only_what_the_package_saves():
    allowed = allowed_class_names()
    for name in ("torch.nn.Tanh", "torch.nn.ReLU", "torch.optim.Adam",
                 "stable_baselines3.common.torch_layers.FlattenExtractor", "sb3_decairl.DecActorCriticPolicy",
                 "sb3_decairl.DecRolloutBuffer", "sb3_decairl.PerAgentCriticPolicy", "sb3_decairl.CoGAILPolicy"):
        assert name in allowed
        assert value_to_json(value_from_json({"__class__": name}, "x"), "x") == {"__class__": name}
    for hostile in ("torch.nn.Identity", "torch.optim.LBFGS", "torch.nn.Module", "torch.nn.Sequential",
                    "stable_baselines3.common.torch_layers.NatureCNN"):
        with pytest.raises(ValueError, match=r"policy_kwargs\['activation_fn'\]: unknown class .*may name only \[") as info:
            value_from_json({"__class__": hostile}, "policy_kwargs['activation_fn']")
        assert "'torch.nn.Tanh'" in str(info.value) and "'torch.optim.Adam'" in str(info.value)
    for cls in (th.nn.Identity, th.optim.LBFGS):
        with pytest.raises(ValueError, match="cannot be saved by name; a model file of this package may name only"):
            value_to_json(cls, "policy_kwargs")


@pytest.mark.parametrize("name", COMMITTED)
def test_every_committed_model_passes_its_schema_and_loads(name):
    path = RESULTS / name
    with zipfile.ZipFile(path) as archive:
        member = next(n for n in archive.namelist() if n.endswith(".json"))
        config = json.loads(archive.read(member))
    assert config["format"] in SCHEMAS
    check_model_config(config, str(path), member)
    pytest.importorskip("pybullet")
    assert load_trainer(path).num_timesteps >= 0


def test_a_tensorboard_folder_named_in_a_file_is_not_where_a_loaded_model_writes(onion_demos, tmp_path):
    from sb3_decairl import DecAIRL

    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), onion_demos(200), seed=0, n_steps=8, batch_size=16, n_epochs=1,
                      tensorboard_log=str(tmp_path / "chosen_at_training"))
    trainer.save(tmp_path / "m.zip")
    assert DecAIRL.load(tmp_path / "m.zip").gen_algo.tensorboard_log is None
    asked = DecAIRL.load(tmp_path / "m.zip", tensorboard_log=str(tmp_path / "asked"))
    assert asked.gen_algo.tensorboard_log == str(tmp_path / "asked")
