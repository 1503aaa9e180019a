"""The trainers' typed configs (sb3_decairl.configs) are the single source of each setting a file stores: the
constructor takes every field under its name and default, checks it through the config (the same errors as before),
``_config`` writes exactly the fields (besides the file's state), ``_from_config`` reads them back with the defaults of
files that predate them, and the schema's entries of the settings are the config's, the ones the records held by hand
before (same types, ranges and messages)."""

from __future__ import annotations

import dataclasses
import inspect
import json
import zipfile

import pytest

import sb3_decairl.baselines  # noqa: F401  (registers the baselines)
from sb3_decairl import configs, registry
from sb3_decairl.algorithms import algorithm_class
from sb3_decairl.configs.settings import REQUIRED

#: kind -> its config class and the keys of its file that are not settings (format, class, the trainer's state)
CONVERTED = {
    "dec_airl": (configs.DecAIRLConfig, {"format", "algorithm", "seed", "bc_done", "gen_reward_stats", "reward_net",
                                         "layout", "generator", "obs_normalization", "random_state",
                                         "separate_reward_net"}),
    "ma_airl": (configs.DecAIRLConfig, {"format", "algorithm", "seed", "bc_done", "gen_reward_stats", "reward_net",
                                        "layout", "generator", "obs_normalization", "random_state"}),
    "dec_gail": (configs.DecGAILConfig, {"format", "algorithm", "seed", "bc_done", "gen_reward_stats", "reward_net",
                                         "layout", "generator", "obs_normalization", "random_state"}),
    "co_gail": (configs.CoGAILConfig, {"format", "latent", "discriminator", "seed", "bc_done", "n_rounds", "generator",
                                       "code_coef", "inv_coef", "learning_rate_decay_from"}),
    "supersuit_ppo": (configs.SuperSuitPPOConfig, {"format", "n_envs", "reward_hid_sizes", "seed", "layout", "env_id",
                                                   "ppo", "n_copies"}),
    "bc": (configs.BCConfig, {"format", "algorithm", "seed", "bc_done", "layout", "generator", "obs_normalization"}),
}

#: the schema entries of the settings as the records wrote them by hand before the configs, kind -> name ->
#: (required, what the message says the field must be); the derived ones must be these (no check loosened)
HAND_WRITTEN = {
    "dec_airl": {
        "demo_batch_size": (True, "an int in [1, 4194304]"),
        "n_disc_updates_per_round": (True, "an int in [0, 1000000]"),  # bounded since (a time cost)
        "disc_lr": (True, "a finite number >= 0"),
        "gen_reward": (True, "one of ['airl', 'softplus', 'shaped']"),
        "bc_epochs": (False, "an int in [0, 1000000]"),
        "bc_batch_size": (False, "an int in [1, 4194304]"),
        "bc_lr": (False, "a finite number >= 0"),
        "bc_coef": (False, "a finite number >= 0"),
        "bc_state_weights": (False, "one of ['uniform', 'balanced', 'visited']"),
        "freeze_obs_stats": (False, "true or false"),
        "normalize_gen_reward": (False, "true or false"),
        "actor_warmup_steps": (False, "an int in [0, 4611686018427387904]"),
        "warmup_learning_rate": (False, "null or a finite number >= 0"),
        "uniform_negatives": (False, "a finite number in [0, 1]"),
    },
}
HAND_WRITTEN["ma_airl"] = HAND_WRITTEN["dec_airl"]
HAND_WRITTEN["co_gail"] = {
    "demo_batch_size": (True, "an int in [1, 4194304]"), "disc_epochs": (True, "an int in [0, 1000000]"),
    "disc_warmup_rounds": (True, "an int in [0, 1000000]"), "disc_warmup_epochs": (True, "an int in [0, 1000000]"),
    "disc_lr": (True, "a finite number >= 0"), "grad_penalty": (True, "a finite number >= 0"),
    "bc_epochs": (True, "an int in [0, 1000000]"), "bc_batch_size": (True, "an int in [1, 4194304]"),
    "bc_lr": (True, "a finite number >= 0")}
HAND_WRITTEN["supersuit_ppo"] = {
    "demo_batch_size": (True, "an int in [1, 4194304]"), "n_disc_updates_per_round": (True, "an int in [0, 1000000]"),
    "disc_lr": (True, "a finite number >= 0"), "gen_reward": (True, "one of ['airl', 'softplus', 'shaped']")}
HAND_WRITTEN["bc"] = {"bc_batch_size": (False, "an int in [1, 4194304]"), "bc_lr": (False, "a finite number >= 0")}
HAND_WRITTEN["dec_gail"] = {**{name: (True, expected) for name, (_, expected) in HAND_WRITTEN["dec_airl"].items()},
                            "gen_reward": (True, "one of ['softplus']"), "grad_penalty": (True, "a finite number >= 0")}


def _parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The keyword parameters a trainer's constructor takes, its bases' through ``**kwargs`` included."""
    found: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters
        for name, param in params.items():
            if param.kind in (param.POSITIONAL_OR_KEYWORD, param.KEYWORD_ONLY):
                found.setdefault(name, param)
        if not any(p.kind is p.VAR_KEYWORD and p.name == "kwargs" for p in params.values()):
            break  # this constructor forwards nothing further up
    return found


@pytest.mark.parametrize("kind", sorted(CONVERTED))
def test_the_constructor_takes_every_field_under_its_name_and_default(kind):
    config_class, _ = CONVERTED[kind]
    params = _parameters(algorithm_class(kind))
    for field in dataclasses.fields(config_class):
        assert field.name in params, f"{kind}: the constructor lacks the setting {field.name!r}"
        assert params[field.name].default == field.default, (kind, field.name)
    assert algorithm_class(kind).config_class is config_class


@pytest.mark.parametrize("kind", sorted(CONVERTED))
def test_the_file_holds_the_fields_and_the_state_only(kind, saved):
    config_class, state = CONVERTED[kind]
    with zipfile.ZipFile(saved[kind]) as archive:
        written = json.loads(archive.read(registry.get(kind).config_member))
    assert set(written) - state == set(config_class.field_names())
    assert set(written) >= state - {"obs_normalization", "learning_rate_decay_from", "algorithm", "n_copies",
                                    "separate_reward_net"}
    # the fixture's trainers keep every setting's default
    assert {name: written[name] for name in config_class.field_names()} == config_class().to_dict()


@pytest.mark.parametrize("kind", sorted(CONVERTED))
def test_the_schema_entries_are_the_hand_written_ones(kind):
    config_class, _ = CONVERTED[kind]
    record = registry.get(kind).schema[0]
    derived = {name: (name in record.required, (record.required.get(name) or record.optional[name]).expected)
               for name in config_class.field_names()}
    assert derived == HAND_WRITTEN[kind]
    required, optional = config_class.schema_fields()
    assert set(required) | set(optional) == set(HAND_WRITTEN[kind])


def test_a_file_that_predates_the_settings_reads_as_before():
    old = {"demo_batch_size": 64, "n_disc_updates_per_round": 3, "disc_lr": 5e-4, "gen_reward": "softplus"}
    assert configs.DecAIRLConfig.kwargs_of_file(old) == {
        **old, "bc_epochs": 0, "bc_batch_size": 256, "bc_lr": 1e-3,
        "bc_coef": 0.0,  # files from before the term trained without it (the constructor's default is 1.0)
        "bc_state_weights": "uniform", "freeze_obs_stats": False, "normalize_gen_reward": False,
        "actor_warmup_steps": 0, "warmup_learning_rate": None, "uniform_negatives": 0.0}
    assert configs.DecAIRLConfig.kwargs_of_file({**old, "bc_balance_states": True})["bc_state_weights"] == "balanced"
    assert configs.DecAIRLConfig.kwargs_of_file({**old, "bc_balance_states": True, "bc_state_weights": "visited"})[
        "bc_state_weights"] == "visited"
    assert configs.DecAIRLConfig().bc_coef == 1.0
    with pytest.raises(KeyError):
        configs.DecAIRLConfig.kwargs_of_file({})


def test_a_format_of_its_own_requires_every_field():
    required, optional = configs.DecGAILConfig.schema_fields()
    assert optional == {} and "grad_penalty" in required and "bc_coef" in required
    assert dict(dataclasses.fields(configs.DecGAILConfig)[0].metadata)["setting"].file_default is REQUIRED


@pytest.mark.parametrize("kwargs, error, words", [
    ({"demo_batch_size": 0}, ValueError, "demo_batch_size must be an integer >= 1, got 0"),
    ({"demo_batch_size": 64.0}, TypeError, "demo_batch_size must be an integer"),
    ({"n_disc_updates_per_round": -1}, ValueError, "n_disc_updates_per_round must be an integer >= 0"),
    ({"disc_lr": 0.0}, ValueError, "disc_lr must be > 0.0, got 0.0"),
    ({"gen_reward": "gail"}, ValueError, "gen_reward must be one of ('airl', 'softplus', 'shaped'), got 'gail'"),
    ({"bc_lr": True}, TypeError, "bc_lr must be a number"),
    ({"bc_coef": -1.0}, ValueError, "bc_coef must be >= 0.0"),
    ({"bc_state_weights": "everything"}, ValueError, "bc_state_weights must be one of ('uniform', 'balanced', 'visited')"),
    ({"freeze_obs_stats": 1}, TypeError, "freeze_obs_stats must be a bool, got 1"),
    ({"actor_warmup_steps": -5}, ValueError, "actor_warmup_steps must be an integer >= 0"),
    ({"warmup_learning_rate": -1.0}, ValueError, "warmup_learning_rate must be >= 0.0"),
    ({"uniform_negatives": 1.0}, ValueError, "uniform_negatives must be below 1 (some rollout rows kept), got 1.0"),
    ({"uniform_negatives": 1.5}, ValueError, "uniform_negatives must be <= 1.0, got 1.5"),
])
def test_the_config_checks_as_the_constructor_did(kwargs, error, words):
    with pytest.raises(error) as info:
        configs.DecAIRLConfig(**kwargs)
    assert words in str(info.value)
    with pytest.raises(error) as info:
        configs.DecAIRLConfig.from_kwargs({**kwargs, "not_a_setting": object()})
    assert words in str(info.value)


def test_values_are_normalized_and_none_is_the_default_weighting():
    import numpy as np

    config = configs.DecAIRLConfig(demo_batch_size=np.int64(64), disc_lr=1, freeze_obs_stats=np.bool_(True))
    assert type(config.demo_batch_size) is int and type(config.disc_lr) is float and config.freeze_obs_stats is True
    assert config.bc_state_weights == configs.DEFAULT_BC_STATE_WEIGHTS == "visited"
    assert configs.DecAIRLConfig.kwargs_of_file(configs.DecAIRLConfig.json_of(config)) == config.to_dict()
    with pytest.raises(ValueError, match="DecGAIL's generator reward is GAIL's"):
        configs.DecGAILConfig(gen_reward="airl")
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.disc_lr = 0.5  # type: ignore[misc]


def test_the_configs_are_where_users_look():
    from sb3_decairl.baselines.bc import BCConfig
    from sb3_decairl.baselines.co_gail import CoGAILConfig
    from sb3_decairl.baselines.supersuit_ppo import SuperSuitPPOConfig
    from sb3_decairl.baselines.dec_gail import DecGAILConfig
    from sb3_decairl.dec_airl import DecAIRLConfig

    assert DecAIRLConfig is configs.DecAIRLConfig and DecGAILConfig is configs.DecGAILConfig
    assert BCConfig is configs.BCConfig and CoGAILConfig is configs.CoGAILConfig
    assert SuperSuitPPOConfig is configs.SuperSuitPPOConfig


def test_supersuit_ppo_checks_its_settings_as_the_other_trainers_do():
    """Its own integer check (a ValueError for any refusal) is the shared one now: an integer out of range is the same
    ValueError and message, a value that is not an integer a TypeError, as for every trainer; ``disc_lr`` is checked
    (it was not) within the bound its files always had, so every file it wrote still loads."""
    with pytest.raises(ValueError, match="demo_batch_size must be an integer >= 1, got 0"):
        configs.SuperSuitPPOConfig(demo_batch_size=0)
    with pytest.raises(TypeError, match="n_disc_updates_per_round must be an integer"):
        configs.SuperSuitPPOConfig(n_disc_updates_per_round=1.5)
    with pytest.raises(ValueError, match="disc_lr must be >= 0.0"):
        configs.SuperSuitPPOConfig(disc_lr=-1.0)
    assert configs.SuperSuitPPOConfig(disc_lr=0).disc_lr == 0.0
    with pytest.raises(ValueError, match="gen_reward must be one of"):
        configs.SuperSuitPPOConfig(gen_reward="gail")


def test_co_gail_checks_its_settings_as_the_file_schema_does():
    """The constructor's checks were looser than the schema's (a file they allowed could not be loaded): a batch
    above the schema's bound, a string or an infinite gradient penalty are refused now when the trainer is built."""
    with pytest.raises(ValueError, match="demo_batch_size must be an integer <= 4194304"):
        configs.CoGAILConfig(demo_batch_size=4194305)
    with pytest.raises(TypeError, match="grad_penalty must be a number"):
        configs.CoGAILConfig(grad_penalty="10")
    with pytest.raises(ValueError, match="grad_penalty must be finite"):
        configs.CoGAILConfig(grad_penalty=float("inf"))
    with pytest.raises(ValueError, match="grad_penalty must be >= 0.0, got -1.0"):
        configs.CoGAILConfig(grad_penalty=-1.0)
    with pytest.raises(ValueError, match="disc_lr must be > 0"):
        configs.CoGAILConfig(disc_lr=0.0)


def test_a_bc_file_that_predates_its_settings_reads_as_before():
    assert configs.BCConfig.kwargs_of_file({}) == {"bc_batch_size": 256, "bc_lr": 1e-3}
    with pytest.raises(ValueError, match="bc_lr must be > 0.0, got 0.0"):
        configs.BCConfig(bc_lr=0.0)


#: a value other than the default for every setting of each converted kind (what a round trip through a file keeps)
NOT_DEFAULT = {
    "dec_airl": {"demo_batch_size": 64, "n_disc_updates_per_round": 3, "disc_lr": 5e-4, "gen_reward": "softplus",
                 "bc_epochs": 1, "bc_batch_size": 32, "bc_lr": 2e-3, "bc_coef": 0.5, "bc_state_weights": "balanced",
                 "freeze_obs_stats": True, "normalize_gen_reward": True, "actor_warmup_steps": 100,
                 "warmup_learning_rate": 1e-4, "uniform_negatives": 0.25},
    "bc": {"bc_batch_size": 32, "bc_lr": 2e-3},
    "co_gail": {"demo_batch_size": 64, "disc_epochs": 1, "disc_warmup_rounds": 2, "disc_warmup_epochs": 3,
                "disc_lr": 5e-4, "grad_penalty": 3.0, "bc_epochs": 1, "bc_batch_size": 32, "bc_lr": 2e-3},
    "supersuit_ppo": {"demo_batch_size": 64, "n_disc_updates_per_round": 3, "disc_lr": 5e-4, "gen_reward": "shaped"},
}
NOT_DEFAULT["ma_airl"] = {**NOT_DEFAULT["dec_airl"], "uniform_negatives": 0.0}  # no joint log pi for the mixture
NOT_DEFAULT["dec_gail"] = {**NOT_DEFAULT["dec_airl"], "gen_reward": "softplus", "uniform_negatives": 0.0,
                           "grad_penalty": 3.0}


@pytest.mark.parametrize("kind", sorted(NOT_DEFAULT))
def test_a_config_builds_its_trainer_and_a_file_keeps_every_setting(kind, onion_demos, tmp_path):
    from sb3_decairl.envs import OnionSortingVecEnv

    config_class, _ = CONVERTED[kind]
    config = config_class(**NOT_DEFAULT[kind])
    same = {name for name, value in config.to_dict().items() if value == getattr(config_class(), name)}
    assert same == ({"uniform_negatives"} | ({"gen_reward"} if kind == "dec_gail" else set())
                    if kind in ("ma_airl", "dec_gail") else set())  # each a setting the model does not take
    cls = algorithm_class(kind)
    env = "sb3_decairl/OnionSorting-v0" if kind == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
    trainer = cls(env, onion_demos(300), seed=0, n_steps=16, batch_size=16, **config.to_dict())
    assert config_class.json_of(trainer) == config.to_dict()
    trainer.save(tmp_path / "m.zip")
    loaded = cls.load(tmp_path / "m.zip")
    assert config_class.json_of(loaded) == config.to_dict()


def test_a_setting_cannot_also_be_a_field_of_the_files_record():
    from sb3_decairl.configs.settings import file_schema
    from sb3_decairl.persistence import records

    with pytest.raises(RuntimeError, match=r"BCConfig's settings \['bc_batch_size'\] are fields of the file's record"):
        file_schema(configs.BCConfig, records.Record({**records.BC_FIELDS.required, "bc_batch_size": records.Int(1)}),
                    ())
    record, checks = file_schema(configs.BCConfig, records.BC_FIELDS, ("check",))
    assert checks == ("check",) and list(record.required)[0] == "format" and "bc_lr" in record.optional
