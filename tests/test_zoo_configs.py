"""The zoo configs: shipped as package data (``sb3_decairl/zoo_configs/<algo>.yml``, what a wheel holds), named by
``--conf-file <algo>``, and equal to the copies a clone keeps under ``zoo_configs/`` for the README's paths."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from sb3_decairl import registry
from sb3_decairl.zoo import CONFIG_DIR, config_names, config_path, resolve_conf_file

ROOT = pathlib.Path(__file__).resolve().parents[1]
CLONE_CONFIGS = ROOT / "zoo_configs"


def test_the_clone_copies_equal_the_shipped_configs():
    if not CLONE_CONFIGS.is_dir():
        pytest.skip("not run from a clone (no zoo_configs/ beside tests/)")
    shipped = {p.name: p.read_bytes() for p in CONFIG_DIR.glob("*.yml")}
    clone = {p.name: p.read_bytes() for p in CLONE_CONFIGS.glob("*.yml")}
    assert sorted(clone) == sorted(shipped), "zoo_configs/ and sb3_decairl/zoo_configs/ hold different files"
    differ = [name for name in shipped if shipped[name] != clone[name]]
    assert not differ, (f"zoo_configs/ and sb3_decairl/zoo_configs/ differ in {differ}: edit both alike (the wheel ships "
                        "sb3_decairl/zoo_configs/; the README's commands read zoo_configs/), e.g. "
                        "cp sb3_decairl/zoo_configs/*.yml zoo_configs/")


def test_every_zoo_algorithm_has_a_shipped_config():
    assert config_names() == sorted(a.key for a in registry.zoo_algorithms())
    for name in config_names():
        path = config_path(name)
        assert path.is_absolute() and path.is_file() and path.parent == CONFIG_DIR
        assert isinstance(yaml.safe_load(path.read_text()), dict)


def test_an_unknown_name_is_refused_with_the_shipped_names():
    with pytest.raises(ValueError, match="dec_airl"):
        config_path("dec_air")
    with pytest.raises(SystemExit, match="no shipped zoo config"):
        resolve_conf_file(["--algo", "dec_airl", "--conf-file", "dec_air"])


def test_a_shipped_name_becomes_its_path_and_anything_else_stays():
    shipped = str(config_path("dec_airl"))
    assert resolve_conf_file(["--conf-file", "dec_airl", "-n", "8"]) == ["--conf-file", shipped, "-n", "8"]
    assert resolve_conf_file(["-conf", "dec_airl"]) == ["-conf", shipped]
    assert resolve_conf_file(["--conf-file=dec_airl"]) == [f"--conf-file={shipped}"]
    for value in ("zoo_configs/dec_airl.yml", "dec_airl.yml", "my_params.py", "yaml", "mypkg.hyperparams"):
        assert resolve_conf_file(["--conf-file", value]) == ["--conf-file", value]  # rl-zoo3's: a file or a module
    assert resolve_conf_file(["--env", "dec_airl"]) == ["--env", "dec_airl"]


def test_the_zoo_trains_with_a_shipped_config_by_name(tmp_path, monkeypatch):
    pytest.importorskip("rl_zoo3")
    from sb3_decairl.zoo import main

    monkeypatch.chdir(tmp_path)  # no zoo_configs/ here: the name alone finds the file
    main(["train", "--algo", "dec_ppo", "--env", "sb3_decairl/OnionSorting-v0", "--conf-file", "dec_ppo", "-n", "64",
          "--eval-freq", "-1", "-f", "logs", "--seed", "0",
          "-params", "n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1"])
    run = next((tmp_path / "logs" / "dec_ppo").glob("*/sb3_decairl-OnionSorting-v0"))
    # rl-zoo3's args.yml: an OrderedDict of [name, value] pairs
    args = yaml.safe_load((run / "args.yml").read_text().replace("!!python/object/apply:collections.OrderedDict", ""))
    assert dict(args[0])["conf_file"] == str(config_path("dec_ppo"))
    assert sorted((tmp_path / "logs" / "dec_ppo").glob("*/*.zip"))
