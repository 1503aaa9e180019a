"""rl-zoo3 hook-up: register DecPPO and DecAIRL as zoo algorithms and run the zoo's train/enjoy/record-video.

rl-zoo3 keeps its algorithms in the module dict ``rl_zoo3.ALGOS`` shared by its ``train``,
``exp_manager``, ``enjoy`` and ``record_video`` modules, and its hyperparameter samplers in
``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER`` (looked up by ``exp_manager``); adding entries before
``train()`` parses ``--algo`` is the documented plug-in route (as SBX does). Use::

    python -m sb3_decairl.zoo train --algo dec_ppo --env sb3_decairl/Feeding-v0 \
        --conf-file dec_ppo
    python -m sb3_decairl.zoo train --algo dec_ppo --env sb3_decairl/OnionSorting-v0 \
        --conf-file zoo_configs/dec_ppo.yml -optimize --n-trials 20 \
        --storage sqlite:///dec_ppo_onion.db --study-name dec_ppo_onion
    python -m sb3_decairl.zoo enjoy --algo dec_ppo --env sb3_decairl/Feeding-v0 -f logs/
    python -m sb3_decairl.zoo record-video --algo dec_ppo --env sb3_decairl/OnionSorting-v0 -f logs/ -n 200

``--gym-packages sb3_decairl`` (added for ``train`` and ``enjoy`` when missing) registers the joint
envs in every (sub)process. ``train --conf-file NAME`` (``-conf NAME``), NAME the name of a config the package
ships (``dec_ppo``, ``dec_airl``, ...: :func:`config_names`), reads that file (:func:`config_path`); a path
(``zoo_configs/dec_ppo.yml`` in a clone, whose ``zoo_configs/`` holds the same files) or a Python module name goes
to rl-zoo3 as before. ``train`` also takes ``--search-space name:value ...`` (our option, not
the zoo's) to narrow the ``-optimize`` search space (:mod:`sb3_decairl.zoo_samplers`).

Invalid-action masks: DecPPO reads the training env's masks itself, but the zoo's evaluation
(``EvalCallback``, the ``-optimize`` objective), ``enjoy`` and ``record_video`` call ``predict``
without them, and the onion line ends an episode on an invalid action. The zoo's evaluation callbacks
are therefore replaced by mask-aware ones (sb3-contrib's masked evaluation, used when the eval env
offers ``action_masks()`` and the model's ``predict`` takes them), and ``enjoy``/``record-video`` give
the loaded model the masks of the env it is run on.
"""

from __future__ import annotations

import contextlib
import importlib.util
import pathlib
import runpy
import sys
from collections.abc import Callable, Iterator
from types import ModuleType
from typing import Any

from sb3_decairl import registry
from sb3_decairl.evaluation.masks import env_action_masks, with_env_action_masks  # noqa: F401  (part of this module's API)
from sb3_decairl.evaluation.masks import env_has_masks as _env_has_masks
from sb3_decairl.evaluation.masks import model_takes_masks as _model_takes_masks
from sb3_decairl.zoo_safety import RefusedZooFile, safe_zoo_log_files
from sb3_decairl.zoo_samplers import (
    convert_dec_airl_params,
    convert_dec_ppo_params,
    parse_search_space,
    sample_dec_airl_params,
    sample_dec_ppo_params,
    set_search_space,
)

#: zoo key -> class name: DecPPO, DecAIRL and the baselines, every algorithm the registry offers the zoo
#: (:mod:`sb3_decairl.registry`)
ZOO_ALGOS: dict[str, str] = {a.key: a.class_name for a in registry.zoo_algorithms()}
ZOO_SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {"dec_ppo": sample_dec_ppo_params, "dec_airl": sample_dec_airl_params}
ZOO_CONVERTERS: dict[str, Callable[..., dict[str, Any]]] = {"dec_ppo": convert_dec_ppo_params, "dec_airl": convert_dec_airl_params}
COMMANDS = ("train", "enjoy", "record-video")
#: the rl-zoo3 configs the package ships, one ``<algo>.yml`` each (package data, in the wheel; a clone holds equal
#: copies under ``zoo_configs/`` at its root for the README's ``--conf-file zoo_configs/<algo>.yml``)
CONFIG_DIR = pathlib.Path(__file__).resolve().parent / "zoo_configs"
_ZOO_MODULES = ("rl_zoo3", "rl_zoo3.utils", "rl_zoo3.hyperparams_opt", "rl_zoo3.exp_manager", "rl_zoo3.train", "rl_zoo3.enjoy")


def config_names() -> list[str]:
    """The names of the shipped zoo configs (``["bc", "co_gail", "dec_airl", ...]``), each an ``--algo`` key."""
    return sorted(path.stem for path in CONFIG_DIR.glob("*.yml"))


def config_path(algo: str) -> pathlib.Path:
    """The shipped rl-zoo3 config of ``algo``, what ``--conf-file ALGO`` names.

    :param algo: a zoo key with a shipped config (:func:`config_names`), e.g. ``"dec_airl"``
    :return: the absolute path of ``sb3_decairl/zoo_configs/<algo>.yml`` in the installed package
    :raises ValueError: when the package ships no config of that name
    """
    if algo not in config_names():
        raise ValueError(f"no shipped zoo config {algo!r}; the package ships {', '.join(config_names())}")
    return CONFIG_DIR / f"{algo}.yml"


_CONF_OPTIONS = ("--conf-file", "-conf")


def resolve_conf_file(args: list[str]) -> list[str]:
    """``args`` with the value of ``--conf-file``/``-conf`` (also ``--conf-file=VALUE``) replaced by the shipped file's
    path when it is a shipped config's name (:func:`config_names`); any other value is left as it is, for rl-zoo3 (a
    ``.yml``/``.py`` path or a Python module with ``hyperparams``).

    :raises SystemExit: when the value is a bare name that is neither a shipped config nor an importable module
    """
    out = list(args)
    for i, arg in enumerate(out):
        option, sep, value = arg.partition("=")
        if option not in _CONF_OPTIONS or (not sep and i + 1 >= len(out)):
            continue
        value = value if sep else out[i + 1]
        if value in config_names():
            resolved = str(config_path(value))
            if sep:
                out[i] = f"{option}={resolved}"
            else:
                out[i + 1] = resolved
        elif value.isidentifier() and not _module_exists(value):
            raise SystemExit(f"{option} {value}: no shipped zoo config of that name (the package ships "
                             f"{', '.join(config_names())}) and no Python module; give a .yml path or one of those "
                             "names")
    return out


def _module_exists(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _import_zoo() -> dict[str, ModuleType]:
    """Import the rl-zoo3 modules that hold the tables; name the module that is missing if that fails."""
    import importlib

    modules = {}
    for name in _ZOO_MODULES:
        try:
            modules[name] = importlib.import_module(name)
        except ImportError as error:
            missing = error.name or "?"
            hint = (
                "rl-zoo3 is not installed"
                if missing.split(".")[0] == "rl_zoo3" and name == _ZOO_MODULES[0]
                else f"importing {name} failed because module {missing!r} could not be imported"
            )
            raise ImportError(
                f"{hint} ({error}); install the extra: pip install 'sb3-decairl[zoo]'", name=missing
            ) from error
    return modules


def register_zoo_algos() -> None:
    """Add ``dec_ppo``, ``dec_airl`` and the baselines (``ma_airl``, ``dec_gail``, ``co_gail``, ``bc``,
    ``supersuit_ppo``: :data:`ZOO_ALGOS`, the registry's) to rl-zoo3's tables (idempotent). Hyperparameter samplers
    exist for ``dec_ppo`` and ``dec_airl`` (``-optimize``).

    Algorithms go to ``ALGOS`` (shared by the zoo's modules), samplers and converters to
    ``HYPERPARAMS_SAMPLER``/``HYPERPARAMS_CONVERTER`` in every module that holds them, and the zoo's
    evaluation callbacks in ``exp_manager`` become the mask-aware ones of this module.

    :raises ImportError: when rl-zoo3 or one of its own imports is missing (the error's ``name`` is the
        missing module, e.g. ``"requests"``)
    """
    modules = _import_zoo()
    from sb3_decairl.common import compat

    zoo = modules["rl_zoo3"]
    for key in ZOO_ALGOS:
        zoo.ALGOS[key] = registry.get(key).load_class()
    for module in modules.values():
        if hasattr(module, "ALGOS"):
            module.ALGOS = zoo.ALGOS
    for module in (modules["rl_zoo3.hyperparams_opt"], modules["rl_zoo3.exp_manager"]):
        for table, entries in zip(compat.zoo_hyperparameter_tables(module), (ZOO_SAMPLERS, ZOO_CONVERTERS)):
            table.update(entries)
    exp_manager = modules["rl_zoo3.exp_manager"]
    exp_manager.EvalCallback = mask_aware_eval_callback()
    exp_manager.TrialEvalCallback = mask_aware_trial_eval_callback()


# ---------------------------------------------------------------------- masks at evaluation time
_CALLBACK_CLASSES: dict[str, type] = {}


def match_normalization_wrappers(training_env: Any, eval_env: Any) -> None:
    """Give ``eval_env`` the :class:`~sb3_decairl.common.raw_terminal_obs.KeepRawTerminalObservation` layer that
    DecPPO puts beneath the training env's ``VecNormalize``.

    SB3's ``sync_envs_normalization`` (run by ``EvalCallback`` before each evaluation) walks both
    wrapper chains in step and fails when they differ; the zoo builds its eval env as
    ``VecNormalize(DummyVecEnv)``. The layer only copies terminal observations in the infos.

    :param training_env: the model's VecEnv
    :param eval_env: the evaluation VecEnv (changed in place)
    """
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    from sb3_decairl.common.raw_terminal_obs import KeepRawTerminalObservation, keep_raw_terminal_observations

    train, evaluation = training_env, eval_env
    while isinstance(train, VecEnvWrapper) and isinstance(evaluation, VecEnvWrapper):
        if (isinstance(train, VecNormalize) and isinstance(evaluation, VecNormalize)
                and isinstance(train.venv, KeepRawTerminalObservation)
                and not isinstance(evaluation.venv, KeepRawTerminalObservation)):
            keep_raw_terminal_observations(evaluation)
        train, evaluation = train.venv, evaluation.venv


def mask_aware_eval_callback() -> type:
    """An ``EvalCallback`` that evaluates with the eval env's action masks when it has them.

    It is sb3-contrib's ``MaskableEvalCallback`` with masking switched on only when the eval env offers
    ``action_masks()`` and the model's ``predict`` takes ``action_masks`` (DecPPO, DecAIRL, MaskablePPO);
    otherwise it evaluates exactly as SB3's ``EvalCallback``. Before each evaluation it also matches the
    eval env's wrappers to DecPPO's training env (:func:`match_normalization_wrappers`), so the
    ``VecNormalize`` statistics sync (``normalize: true``, the feeding configs).
    """
    if "eval" not in _CALLBACK_CLASSES:
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

        class MaskAwareEvalCallback(MaskableEvalCallback):
            """``EvalCallback`` that passes the eval env's action masks to ``predict`` where both support them."""

            def __init__(self, *args: Any, **kwargs: Any) -> None:
                kwargs.setdefault("use_masking", False)
                super().__init__(*args, **kwargs)

            def _init_callback(self) -> None:
                super()._init_callback()
                self.use_masking = _env_has_masks(self.eval_env) and _model_takes_masks(self.model)

            def _on_step(self) -> bool:
                if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                    match_normalization_wrappers(self.training_env, self.eval_env)
                return super()._on_step()

        _CALLBACK_CLASSES["eval"] = MaskAwareEvalCallback
    return _CALLBACK_CLASSES["eval"]


def mask_aware_trial_eval_callback() -> type:
    """rl-zoo3's ``TrialEvalCallback`` (the ``-optimize`` objective) on top of :func:`mask_aware_eval_callback`."""
    if "trial" not in _CALLBACK_CLASSES:
        from rl_zoo3.callbacks import TrialEvalCallback

        class MaskAwareTrialEvalCallback(TrialEvalCallback, mask_aware_eval_callback()):  # type: ignore[misc]
            """The zoo's trial evaluation and pruning, with masked evaluation where supported."""

        _CALLBACK_CLASSES["trial"] = MaskAwareTrialEvalCallback
    return _CALLBACK_CLASSES["trial"]


class _MaskingLoader:
    """Stands for an algorithm class in the zoo's ``ALGOS`` during ``enjoy``/``record_video``: ``load``
    loads the model and gives it the masks of the test env (the ``env`` argument or the last env that
    ``create_test_env`` made); a model file the package refuses (a ``ValueError`` naming the file, the member and the
    field) ends the command with that one line (a :class:`~sb3_decairl.zoo_safety.RefusedZooFile`)."""

    def __init__(self, cls: type, test_envs: list[Any]) -> None:
        self.cls = cls
        self.test_envs = test_envs

    def load(self, path: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            model = self.cls.load(path, *args, **kwargs)
        except (ValueError, FileNotFoundError) as error:
            raise RefusedZooFile(" ".join(str(error).split())) from None
        env = kwargs.get("env") or (self.test_envs[-1] if self.test_envs else None)
        return with_env_action_masks(model, env)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.cls, name)


@contextlib.contextmanager
def _test_time_masks(modules: list[ModuleType]) -> Iterator[None]:
    """Within the block, ``create_test_env`` and ``ALGOS`` of ``modules`` give loaded Dec models the test env's masks."""
    import rl_zoo3

    test_envs: list[Any] = []
    saved = [(m, m.__dict__.get("create_test_env"), m.__dict__.get("ALGOS")) for m in modules]

    def recording_create_test_env(*args: Any, **kwargs: Any) -> Any:
        env = original(*args, **kwargs)
        test_envs.append(env)
        return env

    original = rl_zoo3.utils.__dict__["create_test_env"]
    algos = dict(rl_zoo3.ALGOS)
    for key in ZOO_ALGOS:
        algos[key] = _MaskingLoader(rl_zoo3.ALGOS[key], test_envs)  # type: ignore[assignment]
    try:
        for module, _, _ in saved:
            module.create_test_env = recording_create_test_env
            module.ALGOS = algos
        yield
    finally:
        for module, create, table in saved:
            if create is not None:
                module.create_test_env = create
            if table is not None:
                module.ALGOS = table


# ---------------------------------------------------------------------- command line
def _pop_search_space(args: list[str]) -> tuple[list[str], list[str]]:
    """Split ``--search-space a:b c:d`` (until the next option) off the zoo's arguments."""
    rest: list[str] = []
    items: list[str] = []
    i = 0
    while i < len(args):
        if args[i] == "--search-space":
            i += 1
            start = i
            while i < len(args) and not args[i].startswith("-"):
                items.append(args[i])
                i += 1
            if i == start:
                raise ValueError("--search-space needs at least one name:value entry")
            continue
        rest.append(args[i])
        i += 1
    return rest, items


def _pop_num_threads(args: list[str]) -> list[str]:
    """Take ``--num-threads N`` (as ``train`` and ``enjoy`` have it) off ``record-video``'s arguments and set torch's
    threads: rl-zoo3's ``record_video`` has no such option, and one thread is the fastest for these small nets."""
    if "--num-threads" not in args:
        return args
    at = args.index("--num-threads")
    try:
        threads = int(args[at + 1])
    except (IndexError, ValueError):
        raise SystemExit("--num-threads needs an integer (the number of torch threads)") from None
    if threads > 0:
        import torch

        torch.set_num_threads(threads)
    return args[:at] + args[at + 2 :]


def _check_enjoy_rendering(args: list[str]) -> None:
    """``enjoy`` shows ``rgb_array`` frames with OpenCV: say what to do when it is missing."""
    if "--no-render" in args or "--env-kwargs" not in args:
        return
    start = args.index("--env-kwargs") + 1
    items = []
    for item in args[start:]:
        if item.startswith("-"):
            break
        items.append(item)
    if not any(item.startswith("render_mode:") and "rgb_array" in item for item in items):
        return
    try:
        import cv2  # noqa: F401
    except ImportError:
        raise SystemExit(
            "enjoy shows render_mode 'rgb_array' frames in an OpenCV window (pip install opencv-python, and a display); "
            "on a headless machine add --no-render, or write an MP4 with "
            "`python -m sb3_decairl.zoo record-video --algo ... --env ... -f LOG_FOLDER`"
        ) from None


def main(argv: list[str] | None = None) -> None:
    """``python -m sb3_decairl.zoo train|enjoy|record-video [zoo arguments]``.

    :param argv: the arguments (default ``sys.argv[1:]``); the first is the command
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        raise SystemExit(f"usage: python -m sb3_decairl.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]")
    register_zoo_algos()
    command, rest = argv[0], argv[1:]
    rest, search_items = _pop_search_space(rest)
    if command == "train" and ("-optimize" in rest or "--optimize-hyperparameters" in rest):
        algo = rest[rest.index("--algo") + 1] if "--algo" in rest[:-1] else None
        if algo in ZOO_ALGOS and algo not in ZOO_SAMPLERS:
            raise SystemExit(f"no hyperparameter search space for --algo {algo}; -optimize supports {sorted(ZOO_SAMPLERS)}")
    if search_items:
        if command != "train":
            raise ValueError("--search-space applies to `train ... -optimize` only")
        set_search_space(**parse_search_space(search_items))
    if command == "enjoy":
        _check_enjoy_rendering(rest)
    if command == "record-video":
        rest = _pop_num_threads(rest)
    if command == "train":
        rest = resolve_conf_file(rest)
    if command in ("train", "enjoy") and "--gym-packages" not in rest:
        rest += ["--gym-packages", "sb3_decairl"]
    saved_argv = sys.argv
    sys.argv = [f"rl_zoo3 {command}", *rest]
    try:
        if command == "train":
            from rl_zoo3.train import train

            train()
        elif command == "enjoy":
            import rl_zoo3.enjoy

            with _test_time_masks([rl_zoo3.enjoy]), safe_zoo_log_files():
                rl_zoo3.enjoy.enjoy()
        else:
            import rl_zoo3.utils

            # record_video is a script: it runs on import as __main__ and takes ALGOS and
            # create_test_env from rl_zoo3.utils at that moment
            with _test_time_masks([rl_zoo3.utils]), safe_zoo_log_files():
                runpy.run_module("rl_zoo3.record_video", run_name="__main__", alter_sys=False)
    except RefusedZooFile as error:
        raise SystemExit(f"python -m sb3_decairl.zoo {command}: {error}") from None
    finally:
        sys.argv = saved_argv


if __name__ == "__main__":
    main()
