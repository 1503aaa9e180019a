"""The zoo entry point runs no code from a log folder: rl-zoo3's YAML files are read with a safe loader (a Python tag
other than the OrderedDict / tuple rl-zoo3 writes is refused), a ``normalize`` string that rl-zoo3 would eval() is
refused, and rl-zoo3's unpickling of ``vecnormalize.pkl`` is announced."""

from __future__ import annotations

import pathlib

import pytest

pytest.importorskip("rl_zoo3")

from sb3_decairl.zoo import main  # noqa: E402

CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "zoo_configs"
ONION = "sb3_decairl/OnionSorting-v0"
PAYLOAD = "!!python/object/apply:os.system ['touch {marker}']"


def _train(tmp_path, *params):
    main(["train", "--algo", "dec_ppo", "--env", ONION, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-n", "64",
          "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", *params])
    return next((tmp_path / "logs" / "dec_ppo").glob("*/sb3_decairl-OnionSorting-v0"))


def _enjoy(tmp_path):
    main(["enjoy", "--algo", "dec_ppo", "--env", ONION, "-f", str(tmp_path / "logs"), "-n", "5", "--no-render"])


@pytest.mark.parametrize("name", ["config.yml", "args.yml"])
def test_a_python_tag_in_a_log_file_is_refused_and_never_runs(name, tmp_path):
    folder = _train(tmp_path)
    marker = tmp_path / "ran"
    path = folder / name
    path.write_text(path.read_text().rstrip("\n") + f"\n  - - extra\n    - {PAYLOAD.format(marker=marker)}\n")
    with pytest.raises(SystemExit, match="refused"):
        _enjoy(tmp_path)
    assert not marker.exists()


def test_a_normalize_string_that_would_be_evaluated_is_refused(tmp_path):
    folder = _train(tmp_path)
    marker = tmp_path / "ran"
    config = folder / "config.yml"
    config.write_text(config.read_text().rstrip("\n")
                      + f"\n  - - normalize\n    - \"__import__('os').system('touch {marker}')\"\n")
    with pytest.raises(SystemExit, match="would eval"):
        _enjoy(tmp_path)
    assert not marker.exists()


def test_the_files_rl_zoo_writes_load_and_its_unpickling_is_announced(tmp_path, capsys):
    _train(tmp_path, "normalize:True")
    with pytest.warns(UserWarning, match="rl-zoo3 unpickles .*vecnormalize.pkl"):
        _enjoy(tmp_path)
    assert "Atari" not in capsys.readouterr().err
