"""The one registry of algorithms (``sb3_decairl.registry``): every registered trainer trains on the onion line for a
tiny budget, saves, loads through ``load_trainer`` and is offered by the CLI and the zoo; the package's older tables
(``ALGORITHMS``, ``ZOO_ALGOS``, the CLI's options, the file schemas, the class table) are views of it."""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

from sb3_decairl import registry
from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer, trainer_class_of
from sb3_decairl.cli import UsageError, _ALGO_OPTIONS, _check_algo_options, build_parser
from sb3_decairl.persistence.schema import SCHEMAS, register_schema

ROOT = pathlib.Path(__file__).resolve().parents[1]
ONION = "sb3_decairl/OnionSorting-v0"
TRAINERS = [a.key for a in registry.trainers()]


@pytest.fixture(scope="module")
def demos():
    from sb3_decairl.tasks import record_onion_demos

    return record_onion_demos(n_pairs=300, seed=0)


@pytest.mark.parametrize("key", TRAINERS)
def test_every_trainer_trains_saves_loads_and_is_offered(key, demos, tmp_path):
    entry = registry.get(key)
    cls = entry.load_class()
    trainer = cls(ONION, demos, n_envs=2, seed=0, n_steps=16, batch_size=16).learn(64)
    trainer.save(tmp_path / "m.zip")
    assert trainer_class_of(tmp_path / "m.zip") is cls
    loaded = load_trainer(tmp_path / "m.zip")
    assert type(loaded) is cls and loaded.num_timesteps == trainer.num_timesteps
    obs = demos.obs[:20]
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], trainer.predict(obs, deterministic=True)[0])
    # the file is the entry's: its member and format, checked against the format's schema
    assert cls.file_layout[:2] == (entry.config_member, entry.file_format)
    assert SCHEMAS[entry.file_format] is entry.schema
    # offered by the command line and by the zoo, with an onion entry in its zoo config
    assert key in _ALGO_OPTIONS and key in _algo_choices()
    assert entry.zoo
    assert ONION in yaml.safe_load((ROOT / "zoo_configs" / f"{key}.yml").read_text())


def _algo_choices() -> list[str]:
    """The choices of ``sb3-decairl train --algo``."""
    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return next(action.choices for action in commands.choices["train"]._actions if action.dest == "algo")


def test_the_old_tables_are_views_of_the_registry():
    from sb3_decairl.zoo import ZOO_ALGOS, ZOO_CONVERTERS, ZOO_SAMPLERS

    assert ALGORITHMS == {a.key: a.class_name for a in registry.ALGORITHM_TABLE if a.is_trainer}
    assert ZOO_ALGOS == {a.key: a.class_name for a in registry.ALGORITHM_TABLE if a.zoo}
    assert _ALGO_OPTIONS == {a.key: set(a.cli_options) for a in registry.ALGORITHM_TABLE if a.cli_options is not None}
    assert sorted(_algo_choices()) == sorted(_ALGO_OPTIONS)
    assert set(ZOO_SAMPLERS) <= set(ZOO_ALGOS) and set(ZOO_CONVERTERS) <= set(ZOO_ALGOS)
    # every entry's format (DecPPO's too, since it has a file of the package's own) and LocalPolicy's
    assert {a.file_format for a in registry.ALGORITHM_TABLE} | {"sb3_decairl.LocalPolicy/2"} == set(SCHEMAS)
    for entry in registry.ALGORITHM_TABLE:
        assert entry.load_class().__name__ == entry.class_name
    for entry in registry.trainers():
        assert algorithm_class(entry.key) is algorithm_class(entry.class_name) is entry.load_class()
    assert "dec_gail" in ALGORITHMS and "dec_ppo" in ZOO_ALGOS and "dec_ppo" not in ALGORITHMS
    with pytest.raises(ValueError, match="unknown algorithm 'dec_ppo'"):
        algorithm_class("dec_ppo")  # not a trainer from demonstrations


@pytest.mark.parametrize("key", sorted(_ALGO_OPTIONS))
def test_the_command_line_refuses_exactly_the_options_an_entry_does_not_take(key):
    for option in registry.CLI_OPTIONS:
        args = argparse.Namespace(algo=key, **{o: ("x" if o == option else None) for o in registry.CLI_OPTIONS})
        if option in registry.get(key).cli_options:
            _check_algo_options(args)
        else:
            with pytest.raises(UsageError, match=f"--{option.replace('_', '-')} does not apply to --algo {key}"):
                _check_algo_options(args)


def test_the_zoo_gets_every_zoo_entry():
    pytest.importorskip("rl_zoo3")
    import rl_zoo3

    from sb3_decairl.zoo import register_zoo_algos

    register_zoo_algos()
    for entry in registry.zoo_algorithms():
        assert rl_zoo3.ALGOS[entry.key] is entry.load_class()


def test_an_entry_is_checked_against_its_class_and_its_fields():
    wrong_file = registry.Algorithm("x", "sb3_decairl.dec_airl.dec_airl:DecAIRL", "bc.json", "sb3_decairl.BC/1",
                                    SCHEMAS["sb3_decairl.BC/1"])
    with pytest.raises(RuntimeError, match="names the file .*'bc.json'.* but DecAIRL.file_layout is"):
        wrong_file.load_class()
    with pytest.raises(ValueError, match="unknown command-line options \\['evil'\\]"):
        registry.Algorithm("x", "m:C", "x.json", "x/1", SCHEMAS["sb3_decairl.BC/1"], frozenset({"evil"}))
    with pytest.raises(ValueError, match="member, format and schema together"):
        registry.Algorithm("x", "m:C", "x.json", None)
    with pytest.raises(ValueError, match="'module:ClassName'"):
        registry.Algorithm("x", "sb3_decairl.DecAIRL")
    with pytest.raises(ValueError, match="already has another schema"):
        register_schema("sb3_decairl.DecAIRL/2", SCHEMAS["sb3_decairl.BC/1"])
    register_schema("sb3_decairl.DecAIRL/2", SCHEMAS["sb3_decairl.DecAIRL/2"])  # the same again: nothing changes


def test_the_ground_floor_gets_schemas_and_classes_from_the_registry_alone():
    """In a fresh process that imports only ``common/model_io``: the package's ``__init__`` installs the registry, so
    every trainer format has its schema and the class table holds every algorithm's policies, though nothing imported
    the baselines (``common/`` imports nothing above it, tests/test_package_layout.py)."""
    code = (
        "import sys\n"
        "from sb3_decairl.persistence.classes import allowed_class_names\n"
        "from sb3_decairl.persistence.schema import SCHEMAS\n"
        "assert 'sb3_decairl.baselines' not in sys.modules\n"
        "assert {'sb3_decairl.DecAIRL/2', 'sb3_decairl.DecGAIL/1', 'sb3_decairl.CoGAIL/1'} <= set(SCHEMAS), SCHEMAS\n"
        "names = allowed_class_names('policy')\n"
        "assert {'sb3_decairl.PerAgentCriticPolicy', 'sb3_decairl.CoGAILPolicy', 'sb3_decairl.DecActorCriticPolicy'}"
        " <= set(names), names\n"
        "assert 'sb3_decairl.baselines' in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
