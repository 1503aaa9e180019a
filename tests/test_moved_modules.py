"""Modules that moved (the domains' flat ``envs`` modules, ``common.demos``): the earlier paths still import, with a
DeprecationWarning naming the new one, and give what they gave; the package itself imports only the new paths."""

from __future__ import annotations

import importlib
import pathlib
import pkgutil
import subprocess
import sys
import warnings

import gymnasium as gym
import pytest

import sb3_decairl
from sb3_decairl.common.deprecation import MOVED_MODULES
from sb3_decairl.envs import FEEDING_ID, ONION_SORTING_ID

OLD_PATHS = sorted(MOVED_MODULES)


def load_env_creator(entry_point: str):
    """What gymnasium makes of an entry-point string ``"module:attribute"``."""
    module, attribute = entry_point.split(":")
    return getattr(importlib.import_module(module), attribute)


def _fresh_import(name: str, monkeypatch) -> tuple[object, list[warnings.WarningMessage]]:
    """Import ``name`` as a first import does (its warning is raised once, at the first import)."""
    monkeypatch.delitem(sys.modules, name, raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(name)
    return module, [w for w in caught if issubclass(w.category, DeprecationWarning)]


@pytest.mark.parametrize("old", OLD_PATHS)
def test_an_earlier_path_warns_with_the_new_one_and_gives_its_names(old, monkeypatch):
    new = importlib.import_module(MOVED_MODULES[old])
    module, caught = _fresh_import(old, monkeypatch)
    assert len(caught) == 1, [str(w.message) for w in caught]
    message = str(caught[0].message)
    assert message.startswith(f"{old} moved to {MOVED_MODULES[old]}") and "import from there" in message
    for name, value in vars(new).items():
        if not (name.startswith("__") and name.endswith("__")):
            assert getattr(module, name) is value, name  # private names too: whatever was importable still is
    assert set(getattr(new, "__all__", [])) <= set(module.__all__)


def test_the_warning_is_the_importers(monkeypatch):
    monkeypatch.delitem(sys.modules, "sb3_decairl.envs.onion_model", raising=False)
    with pytest.warns(DeprecationWarning, match="sb3_decairl.envs.onion.model") as caught:
        from sb3_decairl.envs.onion_model import OnionSortingExpert  # noqa: F401
    assert caught[0].filename == __file__  # so a script's own import shows it under Python's default filters


def test_the_onion_sorting_path_gives_the_vec_env_it_held_before(monkeypatch):
    from sb3_decairl.envs.onion import OnionSortingEnv, OnionSortingVecEnv

    module, caught = _fresh_import("sb3_decairl.envs.onion_sorting", monkeypatch)
    assert module.OnionSortingVecEnv is OnionSortingVecEnv and module.OnionSortingEnv is OnionSortingEnv
    assert "OnionSortingVecEnv: sb3_decairl.envs.onion.vec_env" in str(caught[0].message)
    assert "OnionSortingVecEnv" in module.__all__


def test_the_demos_path_gives_the_file_format_constants(monkeypatch):
    from sb3_decairl.demos import JointDemos, arrays

    module, caught = _fresh_import("sb3_decairl.common.demos", monkeypatch)
    assert module.JointDemos is JointDemos
    assert (module.FORMAT_NAME, module.FORMAT_VERSION, module.BOX_BOUND_RTOL) == (
        arrays.FORMAT_NAME, arrays.FORMAT_VERSION, arrays.BOX_BOUND_RTOL)
    assert "sb3_decairl.demos.arrays" in str(caught[0].message)


def test_the_feeding_package_gives_the_earlier_modules_public_names_silently():
    import sb3_decairl.envs.feeding as feeding
    from sb3_decairl.envs.feeding import env

    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        from sb3_decairl.envs.feeding import (  # noqa: F401
            ROBOT_OBS_DIM, FeedingEnv, feeding_robot_view, feeding_true_state, make_joint_feeding_env)

        for name in feeding.__all__:
            assert getattr(feeding, name) is getattr(env, name), name
        assert feeding.FeedingEnv is env.FeedingEnv and feeding.scene.__name__ == "sb3_decairl.envs.feeding.scene"
        assert set(feeding.__all__) <= set(dir(feeding))
    # the earlier module's other names (private ones, its imports) still resolve, with a warning
    moved = "sb3_decairl.envs.feeding._touching is now sb3_decairl.envs.feeding.env._touching"
    with pytest.warns(DeprecationWarning, match=moved):
        assert feeding._touching is env._touching
    with pytest.raises(AttributeError, match="no_such_name"):
        feeding.no_such_name  # noqa: B018 - the attribute access is the test


def test_the_feeding_training_settings_import_without_pybullet():
    code = "import sys, sb3_decairl.envs.feeding.training; assert 'pybullet' not in sys.modules, 'pybullet imported'"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]


def test_registered_ids_point_at_the_new_modules_and_earlier_entry_points_still_resolve():
    from sb3_decairl.envs.feeding.env import make_joint_feeding_env
    from sb3_decairl.envs.onion.env import make_joint_onion_sorting_env

    entry_points = {env_id: gym.spec(env_id).entry_point for env_id in (ONION_SORTING_ID, FEEDING_ID)}
    assert entry_points == {
        ONION_SORTING_ID: "sb3_decairl.envs.onion.env:make_joint_onion_sorting_env",
        FEEDING_ID: "sb3_decairl.envs.feeding.env:make_joint_feeding_env",
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        assert load_env_creator(entry_points[ONION_SORTING_ID]) is make_joint_onion_sorting_env
        assert load_env_creator(entry_points[FEEDING_ID]) is make_joint_feeding_env
        # the earlier feeding entry point names the package, which still gives the function
        assert load_env_creator("sb3_decairl.envs.feeding:make_joint_feeding_env") is make_joint_feeding_env
    sys.modules.pop("sb3_decairl.envs.onion_sorting", None)
    with pytest.warns(DeprecationWarning, match="sb3_decairl.envs.onion.env"):
        earlier = load_env_creator("sb3_decairl.envs.onion_sorting:make_joint_onion_sorting_env")
    assert earlier is make_joint_onion_sorting_env


def test_the_package_imports_none_of_its_earlier_paths():
    """Every module of the package imported in a fresh interpreter, with this package's DeprecationWarnings as
    errors: none of its own imports goes through an earlier path."""
    package_dir = pathlib.Path(sb3_decairl.__file__).resolve().parent
    skipped = set(MOVED_MODULES) | {"sb3_decairl.common.imitation_interop"}
    names = sorted(m.name for m in pkgutil.walk_packages([str(package_dir)], "sb3_decairl.") if m.name not in skipped)
    assert "sb3_decairl.envs.onion.tasks" in names and "sb3_decairl.envs.feeding.expert" in names
    code = (
        "import importlib\n"
        "for name in %r:\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except ModuleNotFoundError as error:  # an optional dependency (the zoo's) that is not installed\n"
        "        if (error.name or '').startswith('sb3_decairl'):\n"
        "            raise\n" % names
    )
    result = subprocess.run([sys.executable, "-W", "error:sb3_decairl:DeprecationWarning", "-c", code],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
