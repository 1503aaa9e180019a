"""The zoo entry point runs no code from a log folder: rl-zoo3's YAML files are read with a safe loader (a Python tag
other than the OrderedDict / tuple rl-zoo3 writes is refused), a ``normalize`` string that rl-zoo3 would eval() is
refused, and rl-zoo3's unpickling of ``vecnormalize.pkl`` is announced."""

from __future__ import annotations

import json
import os
import pathlib
import sys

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


# ---------------------------------------------------------------------- entries that name code, bounded YAML
# A log folder made by hand (no training): enjoy and record-video read config.yml and args.yml before they load the
# model, so a placeholder model file is enough. Each folder has its own name, so that a module of one test's folder
# that got imported cannot hide another test's import.
def _hand_made_run(tmp_path, config: str | None = None):
    """A zoo log folder ``logs_<test>/dec_ppo/<env>_1`` under ``tmp_path`` (on ``sys.path``, as the current folder is
    for ``python -m``), with an ``evilwrap.py`` that touches ``tmp_path / "ran"`` when imported; returns the folder
    given to ``-f``, the run's files folder and the dotted name of ``evilwrap.W``."""
    logs = tmp_path / f"logs_{tmp_path.name.replace('-', '_')}"
    run = logs / "dec_ppo" / "sb3_decairl-OnionSorting-v0_1"
    files = run / "sb3_decairl-OnionSorting-v0"
    files.mkdir(parents=True)
    (run / "sb3_decairl-OnionSorting-v0.zip").write_bytes(b"never loaded")
    (files / "evilwrap.py").write_text(f"import pathlib\npathlib.Path({str(tmp_path / 'ran')!r}).touch()\nW = object\n")
    default_config = ("!!python/object/apply:collections.OrderedDict\n- - - n_envs\n    - 1\n  - - policy\n"
                      "    - DecMlpPolicy\n")
    (files / "config.yml").write_text(default_config if config is None else config)
    (files / "args.yml").write_text("!!python/object/apply:collections.OrderedDict\n- - - algo\n    - dec_ppo\n"
                                    "  - - env\n    - sb3_decairl/OnionSorting-v0\n  - - env_kwargs\n    - null\n")
    evil = ".".join([logs.name, "dec_ppo", run.name, files.name, "evilwrap", "W"])
    return logs, files, evil


def _refusal(command: str, logs) -> str:
    """The message of ``python -m sb3_decairl.zoo <command>`` on the hand-made folder (it must refuse)."""
    extra = ["--no-render"] if command == "enjoy" else ["-o", str(logs / "videos")]
    with pytest.raises(SystemExit) as info:
        main([command, "--algo", "dec_ppo", "--env", ONION, "-f", str(logs), "-n", "5", *extra])
    message = str(info.value.code)
    assert message.startswith(f"python -m sb3_decairl.zoo {command}: ") and "\n" not in message, message
    return message


def test_the_hand_made_wrapper_is_a_real_threat_without_the_guard(tmp_path, monkeypatch):
    """Control: rl-zoo3 itself imports (and so runs) the module the entry names, from the current folder."""
    import rl_zoo3.utils

    monkeypatch.syspath_prepend(str(tmp_path))
    _, _, evil = _hand_made_run(tmp_path)
    try:
        rl_zoo3.utils.get_wrapper_class({"env_wrapper": [evil]})
    finally:
        sys.modules.pop(evil.rsplit(".", 1)[0], None)
    assert (tmp_path / "ran").exists()


@pytest.mark.parametrize("command", ["enjoy", "record-video"])
@pytest.mark.parametrize(("entry", "text"), [
    ("env_wrapper", "  - - env_wrapper\n    - - {evil}\n"),
    ("env_wrapper", "  - - env_wrapper\n    - {evil}\n"),
    ("vec_env_wrapper", "  - - vec_env_wrapper\n    - - {evil}:\n          n: 1\n"),
    ("callback", "  - - callback\n    - - {evil}\n"),
    ("policy", "  - - policy\n    - {evil}\n"),
    ("replay_buffer_class", "  - - replay_buffer_class\n    - {evil}\n"),
])
def test_an_entry_naming_code_the_package_does_not_know_is_refused_and_never_runs(command, entry, text, tmp_path,
                                                                                   monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    logs, files, evil = _hand_made_run(tmp_path)
    config = files / "config.yml"
    config.write_text(config.read_text() + text.format(evil=evil))
    message = _refusal(command, logs)
    assert f"{config}: {entry} names {evil!r}" in message and "refused" in message, message
    assert not (tmp_path / "ran").exists()


@pytest.mark.parametrize("value", ["{evil}", "[4]", "-1", "true"])
def test_a_frame_stack_that_is_no_number_of_frames_is_refused(value, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    logs, files, evil = _hand_made_run(tmp_path)
    config = files / "config.yml"
    config.write_text(config.read_text() + f"  - - frame_stack\n    - {value.format(evil=evil)}\n")
    message = _refusal("enjoy", logs)
    assert f"{config}: frame_stack is " in message and "refused" in message, message
    assert not (tmp_path / "ran").exists()


def _billion_laughs() -> str:
    """A 1 KB alias bomb: 10 nested levels of 9 aliases each expand to 9**10 (3.5e9) strings, in 90 aliases."""
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for level in range(1, 11):
        lines.append(f"a{level}: &a{level} [" + ", ".join([f"*a{level - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(("name", "text", "expected"), [
    ("config.yml", _billion_laughs(), "YAML nodes with its aliases expanded"),
    ("args.yml", _billion_laughs(), "YAML nodes with its aliases expanded"),
    ("config.yml", "n_envs: 1\n---\nn_envs: 2\n", "several YAML documents"),
    ("args.yml", "env_kwargs: null\n---\nenv_kwargs: null\n", "several YAML documents"),
    ("config.yml", "- n_envs\n- 1\n", "the top level is a list, not a mapping"),
    ("config.yml", "", "the top level is empty, not a mapping"),
    ("args.yml", "just a string\n", "the top level is a str, not a mapping"),
    ("config.yml", "a: &x [1, *x]\n", "alias inside its own anchor"),
    ("config.yml", "n_envs: [1, 2\n", "not valid YAML"),
])
def test_a_log_file_that_is_not_one_bounded_mapping_is_refused_with_one_line(name, text, expected, tmp_path):
    import time

    logs, files, _ = _hand_made_run(tmp_path, config="n_envs: 1\n" if name == "args.yml" else None)
    (files / name).write_text(text)
    start = time.perf_counter()
    message = _refusal("enjoy", logs)
    assert time.perf_counter() - start < 5
    assert f"{files / name}: " in message and expected in message and "refused" in message, message


def test_the_alias_bomb_is_refused_quickly_and_a_file_over_the_limit_before_parsing(tmp_path):
    import time

    import yaml

    from sb3_decairl.zoo_safety import MAX_FILE_BYTES, MalformedZooFile, ZooLogLoader

    bomb = _billion_laughs()
    assert len(bomb.encode()) <= 1024
    start = time.perf_counter()
    with pytest.raises(MalformedZooFile, match="aliases expanded"):
        yaml.load(bomb, Loader=ZooLogLoader)
    assert time.perf_counter() - start < 0.5
    # a sparse file of NUL bytes: parsing it would fail on the first NUL ("unacceptable character"), so the message
    # says whether it was refused by its size before being read
    big = tmp_path / "config.yml"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    with open(big) as f, pytest.raises(MalformedZooFile, match=f"{MAX_FILE_BYTES + 1} bytes, over the 4 MB"):
        yaml.load(f, Loader=ZooLogLoader)
    with pytest.raises(MalformedZooFile, match="over the 4 MB"):  # a stream without a size is read no further
        yaml.load("a: " + "x" * MAX_FILE_BYTES, Loader=ZooLogLoader)
    with pytest.raises(MalformedZooFile, match="more than 100 YAML aliases"):
        yaml.load("a: &a 1\nb: [" + ", ".join(["*a"] * 101) + "]\n", Loader=ZooLogLoader)


def test_the_files_rl_zoo_writes_and_the_allowed_wrappers_load():
    import rl_zoo3.utils
    import yaml
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_decairl.common.raw_terminal_obs import KeepRawTerminalObservation
    from sb3_decairl.zoo_safety import ZooLogLoader

    text = ("!!python/object/apply:collections.OrderedDict\n- - - frame_stack\n    - 2\n  - - n_envs\n    - 1\n"
            "  - - policy\n    - DecMlpPolicy\n  - - shared\n    - &s [1, 2]\n  - - again\n    - *s\n"
            "  - - vec_env_wrapper\n    - - sb3_decairl.common.raw_terminal_obs.KeepRawTerminalObservation\n"
            "  - - replay_buffer_class\n    - HerReplayBuffer\n  - - t\n    - !!python/tuple [1, 2]\n")
    data = yaml.load(text, Loader=ZooLogLoader)
    assert data["again"] == [1, 2] and data["t"] == (1, 2) and data["frame_stack"] == 2
    wrap = rl_zoo3.utils.get_wrapper_class(data, "vec_env_wrapper")
    assert isinstance(wrap(make_vec_env("CartPole-v1", n_envs=1)), KeepRawTerminalObservation)


def test_the_allowed_names_exist_and_the_committed_configs_name_only_allowed_code():
    import importlib

    import yaml

    from sb3_decairl.zoo_safety import ALLOWED_CODE_NAMES, CODE_ENTRIES, check_code_entries

    assert set(ALLOWED_CODE_NAMES) == set(CODE_ENTRIES)
    for names in ALLOWED_CODE_NAMES.values():
        for name in names - {"HerReplayBuffer"}:
            module, _, attribute = name.rpartition(".")
            assert module.startswith("sb3_decairl.") and isinstance(getattr(importlib.import_module(module), attribute), type)
    configs = sorted(CONFIGS.glob("*.yml"))
    assert configs
    for path in configs:
        for env, entries in yaml.safe_load(path.read_text()).items():
            check_code_entries(entries, f"{path.name}, {env}")  # raises for a name outside the allow-list


@pytest.mark.parametrize("content", ["\ufeffn_envs: 1".encode("utf-16"), bytes(range(128, 256))])
def test_a_log_file_that_is_not_utf8_is_refused_with_one_line(content, tmp_path):
    logs, files, _ = _hand_made_run(tmp_path)
    (files / "config.yml").write_bytes(content)
    assert "not UTF-8 text" in _refusal("enjoy", logs)


def test_a_model_file_the_package_refuses_ends_enjoy_with_its_one_line(tmp_path):
    import zipfile

    folder = _train(tmp_path)
    model = next(folder.parent.glob("*.zip"))
    with zipfile.ZipFile(model) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    config = json.loads(members["dec_ppo.json"])
    config["generator"]["n_envs"] = 10**9
    members["dec_ppo.json"] = json.dumps(config).encode()
    with zipfile.ZipFile(model, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(SystemExit) as info:
        _enjoy(tmp_path)
    message = str(info.value.code)
    assert message.startswith("python -m sb3_decairl.zoo enjoy: ") and "\n" not in message
    assert "n_envs" in message and str(model) in message
