"""Hypothesis over every field of a trainer's JSON member: a hand-edited value (another type, a huge or negative
number, a missing field) either loads or is refused with a ValueError naming the file, never another exception."""

from __future__ import annotations

import json
import zipfile

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

#: examples of the default run, and of the full run behind the ``slow`` marker (``python -m pytest -m slow``)
EXAMPLES, FULL_EXAMPLES = 25, 300


def _paths(value, prefix=()):
    """Every (path, value) of a JSON tree."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, (*prefix, key))
    elif isinstance(value, list) and len(value) <= 8:
        for i, item in enumerate(value):
            yield from _paths(item, (*prefix, i))
    yield prefix, value


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    from sb3_decairl import DecAIRL

    folder = tmp_path_factory.mktemp("fuzz_model")
    demos = record_onion_demos(n_pairs=300, seed=0)
    path = folder / "m.zip"
    DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16).learn(32).save(path)
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    config = json.loads(members["dec_airl.json"])
    leaves = [p for p, _ in _paths(config) if p and not (len(p) > 1 and p[0] == "random_state")]
    return {"folder": folder, "members": members, "config": config, "leaves": leaves}


REPLACEMENTS = st.one_of(st.none(), st.booleans(), st.integers(-(10**30), 10**30), st.floats(allow_nan=True),
                         st.text(max_size=5), st.lists(st.integers(-3, 3), max_size=3), st.just({}), st.just("DELETE"))


def _fuzz(max_examples):
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@_fuzz(EXAMPLES)
@given(data=st.data(), replacement=REPLACEMENTS)
def test_a_hand_edited_field_loads_or_is_a_value_error(saved, data, replacement):
    _edit_and_load(saved, data, replacement)


@pytest.mark.slow
@_fuzz(FULL_EXAMPLES)
@given(data=st.data(), replacement=REPLACEMENTS)
def test_a_hand_edited_field_loads_or_is_a_value_error_full_budget(saved, data, replacement):
    _edit_and_load(saved, data, replacement)


def _edit_and_load(saved, data, replacement):
    path_in_config = data.draw(st.sampled_from(saved["leaves"]))
    config = json.loads(json.dumps(saved["config"]))
    parent = config
    for key in path_in_config[:-1]:
        parent = parent[key]
    if replacement == "DELETE" and isinstance(parent, dict):
        del parent[path_in_config[-1]]
    else:
        parent[path_in_config[-1]] = replacement
    target = saved["folder"] / "edited.zip"
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in saved["members"].items():
            archive.writestr(name, json.dumps(config) if name == "dec_airl.json" else content)
    try:
        load_trainer(target)
    except ValueError as error:
        assert str(target) in str(error), error
