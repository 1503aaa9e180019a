"""Hostile files for the package's no-pickle model format as a stranger would craft them: ``DecPPO.load`` on a tampered
``dec_ppo.json`` (sizes, types, NaN, classes outside the table, missing and extra keys, another trainer's format) or
``generator.pth`` (dtypes, layouts, shapes, members of another structure), zips built to hurt (bombs, 100k members,
duplicates, symlink entries, extra members), special files; ``DecPPO.load_sb3_zip`` and ``LocalPolicy.load`` on files
they do not read; ``DecPPO.save`` where it cannot write, interrupted, or with what load would refuse; the deprecated
import paths. Every refusal is a clear ``ValueError`` (or ``FileNotFoundError`` / ``NotADirectoryError``) naming the
file, and where it is one, the member and the field; nothing hangs; a failed save keeps the previous file."""

from __future__ import annotations

import hashlib
import importlib
import io
import json
import os
import re
import sys
import warnings
import zipfile

import pytest
from time_limits import time_limit
import torch as th

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.dec_ppo import DecPPO, LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

CONFIG, TENSORS = "dec_ppo.json", "generator.pth"
SMALL_NET = {"net_arch": {"pi": [8], "vf": [8]}}



@pytest.fixture(scope="module")
def model(tmp_path_factory):
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=0), n_steps=16, batch_size=32, policy_kwargs=SMALL_NET)
    path = tmp_path_factory.mktemp("dec_ppo") / "model.zip"
    ppo.save(path)
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    return ppo, path, members


def _write(path, members, compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression=compression) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def _torch_bytes(obj):
    buffer = io.BytesIO()
    th.save(obj, buffer)
    return buffer.getvalue()


def _refused(path, pattern, loader=DecPPO.load, error=ValueError):
    with time_limit(20), pytest.raises(error) as caught:
        loader(path)
    message = str(caught.value)
    assert str(path) in message, message
    assert re.search(pattern, message), message
    return message


# ---------------------------------------------------------------------------------------------------- dec_ppo.json
def _set(*keys_and_value):
    *keys, value = keys_and_value

    def edit(config):
        node = config
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return edit


def _delete(*keys):
    def edit(config):
        node = config
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]
    return edit


G, H = ("generator",), ("generator", "hyperparameters")
JSON_CASES = {
    "n_envs huge": (_set(*G, "n_envs", 10**9), "generator.n_envs"),
    "n_envs 10**400": (_set(*G, "n_envs", 10**400), "generator.n_envs"),
    "n_envs a string": (_set(*G, "n_envs", "2"), "generator.n_envs"),
    "n_envs a bool": (_set(*G, "n_envs", True), "generator.n_envs"),
    "n_steps huge": (_set(*H, "n_steps", 10**12), "generator.hyperparameters.n_steps"),
    "n_steps NaN": (_set(*H, "n_steps", float("nan")), "generator.hyperparameters.n_steps"),
    "batch_size huge": (_set(*H, "batch_size", 10**12), "generator.hyperparameters.batch_size"),
    "learning_rate NaN": (_set(*H, "learning_rate", float("nan")), "generator.hyperparameters.learning_rate"),
    "gamma 2": (_set(*H, "gamma", 2.0), "generator.hyperparameters.gamma"),
    "seed negative": (_set(*H, "seed", -1), "generator.hyperparameters.seed"),
    "net_arch too wide": (_set(*H, "policy_kwargs", "net_arch", {"pi": [10**6], "vf": [8]}),
                          "generator.hyperparameters.policy_kwargs.net_arch"),
    "net_arch too many weights": (_set(*H, "policy_kwargs", "net_arch", {"pi": [16384] * 3, "vf": [8]}),
                                  "generator.hyperparameters.policy_kwargs.net_arch"),
    "net_arch 1000 layers": (_set(*H, "policy_kwargs", "net_arch", [8] * 1000),
                             "generator.hyperparameters.policy_kwargs.net_arch"),
    "activation outside the table": (_set(*H, "policy_kwargs", "activation_fn", {"__class__": "os.system"}),
                                     "generator.hyperparameters.policy_kwargs.activation_fn"),
    "optimizer outside the table": (_set(*H, "policy_kwargs", "optimizer_class", {"__class__": "torch.optim.SGD"}),
                                    "generator.hyperparameters.policy_kwargs.optimizer_class"),
    "policy class outside the table": (_set(*G, "policy_class", {"__class__": "builtins.eval"}), "generator.policy_class"),
    "rollout buffer outside the table": (_set(*H, "rollout_buffer_class", {"__class__": "subprocess.Popen"}),
                                         "generator.hyperparameters.rollout_buffer_class"),
    "observation space huge": (_set(*G, "observation_space", "shape", [10**7]), "generator.observation_space"),
    "action space huge": (_set(*G, "action_space", "nvec", [10**9, 6]), "generator.action_space"),
    "agents many": (_set(*H, "policy_kwargs", "agent_layout", "__agent_layout__", "agents", ["a"] * 5000),
                    "generator.hyperparameters.policy_kwargs.agent_layout.__agent_layout__.agents"),
    "counter negative": (_set(*G, "counters", "num_timesteps", -5), "generator.counters.num_timesteps"),
    "episode NaN": (_set(*G, "ep_info_buffer", [{"r": float("nan"), "l": 1, "t": 0.1}]), r"generator.ep_info_buffer\[0\].r"),
    "extra key of the generator": (_set(*G, "evil", 1), "generator"),
    "missing n_envs": (_delete(*G, "n_envs"), "generator.n_envs"),
    "missing counters": (_delete(*G, "counters"), "generator.counters"),
}


@pytest.mark.parametrize("case", sorted(JSON_CASES))
def test_a_tampered_settings_field_is_refused_naming_file_member_and_field(case, model, tmp_path):
    _, _, members = model
    edit, field = JSON_CASES[case]
    config = json.loads(members[CONFIG])
    edit(config)
    path = _write(tmp_path / "m.zip", {**members, CONFIG: json.dumps(config).encode()})
    _refused(path, rf"member '{CONFIG}': field '{field}'")


def test_an_extra_top_level_key_is_refused(model, tmp_path):
    _, _, members = model
    config = {**json.loads(members[CONFIG]), "evil": {"__class__": "os.system"}}
    path = _write(tmp_path / "m.zip", {**members, CONFIG: json.dumps(config).encode()})
    _refused(path, r"top-level key\(s\) \['evil'\]")


def test_a_file_claiming_another_trainers_format_is_refused_by_its_format_not_that_formats_schema(model, tmp_path):
    _, _, members = model
    config = {**json.loads(members[CONFIG]), "format": "sb3_decairl.DecAIRL/2"}
    path = _write(tmp_path / "m.zip", {**members, CONFIG: json.dumps(config).encode()})
    _refused(path, r"has format 'sb3_decairl.DecAIRL/2', expected 'sb3_decairl.DecPPO/1'")


@pytest.mark.parametrize("raw, what", [(b"\x80\x04K\x01.", "a pickle"), (b"\xff\xfe{}", "not JSON"),
                                       (b"[" * 100000 + b"]" * 100000, "nested too deeply")])
def test_a_settings_member_that_is_not_json_is_refused(raw, what, model, tmp_path):
    _, _, members = model
    path = _write(tmp_path / "m.zip", {**members, CONFIG: raw})
    _refused(path, rf"member '{CONFIG}'.*{what}")


# ---------------------------------------------------------------------------------------------------- generator.pth
def _first_weight(content):
    return next(key for key, t in content["policy"].items() if t.dim() == 2)


def _with_weight(edit):
    def change(content):
        key = _first_weight(content)
        content["policy"][key] = edit(content["policy"][key])
        return content
    return change


TENSOR_CASES = {
    "complex": (_with_weight(lambda t: t.to(th.complex64)), r"has dtype complex64"),
    "int8": (_with_weight(lambda t: t.to(th.int8)), r"has dtype int8"),
    "float16": (_with_weight(lambda t: t.half()), r"has dtype float16"),
    "expanded (zero strides)": (_with_weight(lambda t: t[:1].expand_as(t)), r"zero strides"),
    "not contiguous": (_with_weight(lambda t: t.t().contiguous().t()), r"not contiguous"),
    "sparse": (_with_weight(lambda t: t.to_sparse()), r"sparse"),
    "NaN": (_with_weight(lambda t: t.fill_(float("nan"))), r"non-finite"),
    "Adam maximize": (lambda c: (c["policy.optimizer"]["param_groups"][0].__setitem__("maximize", True), c)[1],
                      r"\['maximize'\] must be one of \[False\]"),
    "Adam setting it never has": (lambda c: (c["policy.optimizer"]["param_groups"][0].__setitem__("evil", 5), c)[1],
                                  r"\['evil'\] is not a setting"),
    "policy a list": (lambda c: {**c, "policy": [1, 2]}, r"\['policy'\] must be a module's state dict"),
    "policy a tensor": (lambda c: {**c, "policy": th.zeros(3)}, r"\['policy'\] must be a module's state dict"),
    "policy missing": (lambda c: {"policy.optimizer": c["policy.optimizer"]}, r"must be a dict with the keys"),
    "optimizer missing": (lambda c: {"policy": c["policy"]}, r"must be a dict with the keys"),
    "optimizer a list": (lambda c: {**c, "policy.optimizer": [1]}, r"\['policy.optimizer'\] must be an optimizer"),
    "an extra key": (lambda c: {**c, "evil": th.zeros(2)}, r"must be a dict with the keys .* only"),
    "a list": (lambda c: [c], r"must be a dict with the keys"),
    "a tensor": (lambda c: th.zeros(3), r"must be a dict with the keys"),
}


@pytest.mark.parametrize("case", sorted(TENSOR_CASES))
def test_a_tampered_tensor_member_is_refused_naming_file_and_member(case, model, tmp_path):
    _, _, members = model
    edit, pattern = TENSOR_CASES[case]
    content = edit(th.load(io.BytesIO(members[TENSORS]), weights_only=True))
    path = _write(tmp_path / "m.zip", {**members, TENSORS: _torch_bytes(content)})
    _refused(path, rf"member '{TENSORS}'.*{pattern}|{pattern}.*member '{TENSORS}'")


@pytest.mark.parametrize("edit, detail", [
    (_with_weight(lambda t: th.zeros(t.shape[0], t.shape[1] + 1)), r"size mismatch for mlp_extractor\.\S+weight"),
    (_with_weight(lambda t: th.zeros(3000, 3000)), r"size mismatch"),
    (lambda c: (c["policy"].pop(_first_weight(c)), c)[1], r"Missing key\(s\) in state_dict: \"mlp_extractor"),
    (lambda c: (c["policy"].__setitem__("evil", th.zeros(3)), c)[1], r"Unexpected key\(s\) in state_dict: \"evil\""),
])
def test_tensors_that_do_not_fit_the_model_name_the_key_torch_refused(edit, detail, model, tmp_path):
    """torch puts what is wrong on the second line of its message; the first is only a header."""
    _, _, members = model
    content = edit(th.load(io.BytesIO(members[TENSORS]), weights_only=True))
    path = _write(tmp_path / "m.zip", {**members, TENSORS: _torch_bytes(content)})
    _refused(path, rf"member\(s\) \['{TENSORS}'\] do not fit the model .*{detail}")


@pytest.mark.parametrize("raw", [b"", b"\x80\x04K\x01.", b"{}", os.urandom(512)])
def test_a_tensor_member_that_is_not_a_torch_file_is_refused(raw, model, tmp_path):
    _, _, members = model
    path = _write(tmp_path / "m.zip", {**members, TENSORS: raw})
    _refused(path, rf"member '{TENSORS}' must hold only tensors.*nothing was unpickled")


# ---------------------------------------------------------------------------------------------------- the zip
def test_a_zip_bomb_is_refused_before_it_is_inflated(model, tmp_path):
    _, _, members = model
    path = _write(tmp_path / "bomb.zip", {CONFIG: members[CONFIG], TENSORS: b"\0" * (300 * 2**20)},
                  zipfile.ZIP_DEFLATED)
    assert path.stat().st_size < 2**20
    _refused(path, rf"member '{TENSORS}' declares 314572800 bytes .*refused before reading")


def test_100k_members_are_refused_before_the_directory_is_read(model, tmp_path):
    _, _, members = model
    path = tmp_path / "many.zip"
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for i in range(100_000):
            archive.writestr(f"x{i}", b"")
    _refused(path, r"declares 100002 members, more than the 256")


def test_a_member_twice_is_refused(model, tmp_path):
    _, _, members = model
    path = tmp_path / "dup.zip"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile's "Duplicate name"
        with zipfile.ZipFile(path, "w") as archive:
            for name in (CONFIG, TENSORS, CONFIG):
                archive.writestr(name, members[name])
    _refused(path, r"has the members \['dec_ppo.json'\] more than once")


@pytest.mark.parametrize("extra", ["../../evil", "data", "notes.txt"])
def test_a_member_the_format_never_has_is_refused(extra, model, tmp_path):
    _, _, members = model
    path = _write(tmp_path / "extra.zip", {**members, extra: b"x"})
    _refused(path, rf"holds the member\(s\) \['{re.escape(extra)}'\], which a DecPPO file never has")


def test_a_symlink_entry_is_read_as_its_bytes_never_followed(model, tmp_path):
    _, _, members = model
    path = tmp_path / "link.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(CONFIG, members[CONFIG])
        entry = zipfile.ZipInfo(TENSORS)
        entry.external_attr = 0o120777 << 16  # a symbolic link to /etc/passwd, as unzip would make it
        archive.writestr(entry, b"/etc/passwd")
    _refused(path, rf"member '{TENSORS}' must hold only tensors")


def test_sb3s_pickled_zip_under_any_name_is_refused_naming_load_sb3_zip(model, tmp_path):
    ppo, _, _ = model
    ppo.save_sb3_zip(tmp_path / "sb3.zip")
    renamed = tmp_path / "generator.pth"
    renamed.write_bytes((tmp_path / "sb3.zip").read_bytes())
    _refused(renamed, r"SB3's pickled format .*DecPPO\.load_sb3_zip")
    # and SB3's zip with the package's JSON added: its pickles are extra members
    with zipfile.ZipFile(tmp_path / "sb3.zip", "a") as archive:
        archive.writestr(CONFIG, model[2][CONFIG])
    _refused(tmp_path / "sb3.zip", r"holds the member\(s\) .*'data'.*which a DecPPO file never has")


def test_special_files_and_folders_are_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "fifo.zip")
    os.symlink(tmp_path / "fifo.zip", tmp_path / "link.zip")
    (tmp_path / "folder.zip").mkdir()
    for path in (tmp_path / "fifo.zip", tmp_path / "link.zip"):
        _refused(path, r"not a regular file")
    _refused(tmp_path / "folder.zip", r"is a directory")
    _refused(tmp_path / "folder", r"is a directory")  # ".zip" appended, as SB3 does
    _refused(tmp_path / "nothing", r"no DecPPO file", error=FileNotFoundError)
    for path in (tmp_path / "empty.zip", tmp_path / "random.zip"):
        path.write_bytes(b"" if "empty" in path.name else os.urandom(300))
        _refused(path, r"not a DecPPO file written by DecPPO.save")


def test_load_trainer_refuses_a_dec_ppo_file_and_a_trainer_file_with_extra_members(model, onion_demos, tmp_path):
    from sb3_decairl import DecAIRL

    _, path, members = model
    _refused(path, r"not a file written by a trainer's save", loader=load_trainer)
    trainer_path = tmp_path / "dec_airl.zip"
    DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), onion_demos(300), seed=0, n_steps=16, batch_size=16).save(trainer_path)
    with zipfile.ZipFile(trainer_path) as archive:
        trainer = {name: archive.read(name) for name in archive.namelist()}
    assert load_trainer(trainer_path) is not None
    _refused(_write(tmp_path / "plus.zip", {**trainer, CONFIG: members[CONFIG]}),
             r"holds the member\(s\) \['dec_ppo.json'\], which a DecAIRL file never has", loader=load_trainer)
    _refused(_write(tmp_path / "gen.zip", {**members, "dec_airl.json": trainer["dec_airl.json"]}),
             r"holds the member\(s\) \['dec_ppo.json'\]|must be a dict with the keys", loader=load_trainer)


# ---------------------------------------------------------------------------------------------------- other readers
def test_load_sb3_zip_refuses_what_is_not_an_sb3_zip_without_blocking(model, tmp_path):
    _, path, _ = model
    os.mkfifo(tmp_path / "fifo.zip")
    (tmp_path / "folder").mkdir()
    (tmp_path / "random.bin").write_bytes(os.urandom(200))
    load = DecPPO.load_sb3_zip
    _refused(path, r"not an SB3 zip .*the package's own format: read it with DecPPO\.load", loader=load)
    _refused(tmp_path / "fifo.zip", r"not a regular file", loader=load)
    _refused(tmp_path / "folder", r"is a directory", loader=load)
    _refused(tmp_path / "random.bin", r"not an SB3 zip", loader=load)
    _refused(tmp_path / "nothing", r"no DecPPO", loader=load, error=FileNotFoundError)


def test_load_sb3_zip_still_reads_save_sb3_zips_file(model, tmp_path):
    ppo, _, _ = model
    ppo.save_sb3_zip(tmp_path / "sb3")  # ".zip" appended, as SB3 does
    assert DecPPO.load_sb3_zip(tmp_path / "sb3").n_steps == ppo.n_steps
    assert DecPPO.load_sb3_zip(str(tmp_path / "sb3.zip")).n_steps == ppo.n_steps


def test_local_policy_load_names_the_file_it_was_given_instead_of_torchs_message(model, tmp_path):
    ppo, path, _ = model
    ppo.save_sb3_zip(tmp_path / "sb3.zip")
    _refused(path, r"not a LocalPolicy file .*another class .*'dec_ppo.json'", loader=LocalPolicy.load)
    _refused(tmp_path / "sb3.zip", r"not a LocalPolicy file .*SB3's pickled zip", loader=LocalPolicy.load)
    os.mkfifo(tmp_path / "fifo.zip")
    _refused(tmp_path / "fifo.zip", r"not a regular file", loader=LocalPolicy.load)


# ---------------------------------------------------------------------------------------------------- saving
def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_save_where_it_cannot_write_says_why(model, tmp_path):
    ppo, _, _ = model
    (tmp_path / "folder.zip").mkdir()
    with pytest.raises(IsADirectoryError, match="is a directory"):
        ppo.save(tmp_path / "folder.zip")
    (tmp_path / "a_file").write_text("x")
    for save in (ppo.save, ppo.save_sb3_zip):
        with pytest.raises(NotADirectoryError, match=r"'.*a_file' is a file, not a folder"):
            save(tmp_path / "a_file" / "m.zip")
    os.mkfifo(tmp_path / "fifo.zip")
    with time_limit(10), pytest.raises(ValueError, match="not a regular file"):
        ppo.save(tmp_path / "fifo.zip")


@pytest.mark.parametrize("where", ["torch.save", "fsync", "replace"])
def test_a_save_interrupted_keeps_the_previous_file(where, model, tmp_path, monkeypatch):
    ppo, _, _ = model
    path = tmp_path / "m.zip"
    ppo.save(path)
    before = _digest(path)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt(where)

    import sb3_decairl.persistence.archive as archive

    target = {"torch.save": (archive.th, "save"), "fsync": (os, "fsync"), "replace": (os, "replace")}[where]
    monkeypatch.setattr(*target, interrupt)
    with pytest.raises(KeyboardInterrupt):
        ppo.save(path)
    monkeypatch.undo()
    assert _digest(path) == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.zip"]  # no temporary file left
    assert DecPPO.load(path).n_steps == ppo.n_steps


def test_a_model_load_would_refuse_is_not_saved_over_the_previous_file(tmp_path):
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=0), n_steps=16, batch_size=32, policy_kwargs=SMALL_NET)
    path = tmp_path / "m.zip"
    ppo.save(path)
    before = _digest(path)
    with th.no_grad():
        next(ppo.policy.parameters()).fill_(float("nan"))  # a diverged update
    with pytest.raises(ValueError, match=r"not saved \(the file at .*m.zip.* is kept\).*member 'generator.pth'.*non-finite"):
        ppo.save(path)
    assert _digest(path) == before
    DecPPO.load(path)


# ---------------------------------------------------------------------------------------------------- earlier paths
#: the public names of the modules at their earlier paths (as of commit 588c789)
EARLIER_NAMES = {
    "sb3_decairl.common.model_io": (
        "ACTIVATION_CLASSES CLASS_NAME_ALIASES CLASS_ROLES MODEL_SUFFIX OPTIMIZER_CLASSES SCHEDULE_POINTS SampledSchedule "
        "add_model_class_source allowed_class_names check_archive_members check_optimizer_fits load_optimizer_state "
        "loading_from model_load_path model_save_path open_model_archive read_json_member read_model_file "
        "read_tensor_member register_model_class schedule_to_json space_from_json space_to_json stable_class_name "
        "tensors_do_not_fit value_from_json value_to_json write_model_file"),
    "sb3_decairl.common.model_schema": (
        "ACTOR_OBS ADAM_FLAGS ADAM_STATE_KEYS BC BC_FILE BYTE_TENSORS Bool CO_GAIL CO_GAIL_FILE ClassName DEC_AIRL "
        "DEC_AIRL_FILE DEC_GAIL DEC_GAIL_FILE FileSchema GENERATOR_OPTIMIZER GEN_REWARDS Int LAYOUT LAYOUT_VALUE "
        "LOCAL_POLICY LOCAL_POLICY_FILE ListOf MAX_SEED NON_NEGATIVE_TENSORS Nullable Object OneOf POLICY_KWARGS "
        "REWARD_NET_ACTIVATIONS Real RealArray Record SCHEMAS SEED SPACE SUPERSUIT_PPO SUPERSUIT_PPO_FILE Spec "
        "TENSOR_FLOAT_DTYPES Text Wrapped check_co_gail_learning_rate check_env_copies check_generator_sizes "
        "check_local_policy_sizes check_model_config check_model_tensors check_reward_net_sizes check_rollout_size "
        "generator_spec register_schema"),
    "sb3_decairl.common.file_reading": (
        "CORRUPT_ARCHIVE_ERRORS NPZ_DTYPE_KINDS NPZ_MAX_EXPANSION NPZ_MIN_BUDGET check_regular_file open_regular_file "
        "read_npz zip_entries_declared"),
}


@pytest.mark.parametrize("old", sorted(EARLIER_NAMES))
def test_the_earlier_paths_give_every_name_they_gave_the_same_objects_with_a_deprecation_warning(old, monkeypatch):
    import sb3_decairl.persistence as persistence

    monkeypatch.delitem(sys.modules, old, raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert any(issubclass(w.category, DeprecationWarning) and "sb3_decairl.persistence" in str(w.message)
               for w in caught)
    names = EARLIER_NAMES[old].split()
    assert [n for n in names if not hasattr(module, n)] == []
    homes = [importlib.import_module(f"sb3_decairl.persistence.{m}") for m in
             ("archive", "classes", "values", "schema", "specs", "records", "bounds", "tensors", "reading")]
    configs = importlib.import_module("sb3_decairl.configs")  # the trainers' schemas are built from their configs
    homes.append(configs)
    for name in names:  # the very objects, so that isinstance and identity checks keep working
        record_of = getattr(configs, f"{name}_FILE", None)
        if record_of is not None:  # a trainer's record: the one its schema holds
            assert getattr(module, name) is record_of[0], name
            continue
        assert any(getattr(home, name, object()) is getattr(module, name) for home in homes), name
    assert persistence is not None


def test_amsgrad_loads_with_its_moments_and_is_refused_without_them(tmp_path):
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=0), n_steps=16, batch_size=32, seed=0,
                 policy_kwargs={**SMALL_NET, "optimizer_kwargs": {"amsgrad": True}})
    ppo.learn(32)
    ppo.save(tmp_path / "amsgrad.zip")
    DecPPO.load(tmp_path / "amsgrad.zip", env=OnionSortingVecEnv(2, seed=0)).learn(32)  # a user's optimizer_kwargs
    with zipfile.ZipFile(tmp_path / "amsgrad.zip") as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    tensors = th.load(io.BytesIO(members[TENSORS]), weights_only=True)
    for entry in tensors["policy.optimizer"]["state"].values():
        del entry["max_exp_avg_sq"]
    _refused(_write(tmp_path / "no_max.zip", {**members, TENSORS: _torch_bytes(tensors)}),
             r"has no max_exp_avg_sq, which Adam with amsgrad=True reads")


@pytest.mark.parametrize("key, value", [("eps", 1e30), ("eps", 1e-300), ("weight_decay", 0.5 * 3), ("lr", 1e30)])
def test_adam_settings_no_user_sets_are_refused(key, value, model, tmp_path):
    _, _, members = model
    tensors = th.load(io.BytesIO(members[TENSORS]), weights_only=True)
    tensors["policy.optimizer"]["param_groups"][0][key] = value
    _refused(_write(tmp_path / "m.zip", {**members, TENSORS: _torch_bytes(tensors)}), rf"\['{key}'\] must be a finite")
