"""A :class:`DecPPO` as JSON (constructor hyperparameters, spaces, counters) plus tensors, without SB3's pickles.

``DecPPO.save`` and every trainer save their generator this way, so that loading a file never runs code from it.
"""

from __future__ import annotations

import inspect
import warnings
from collections import deque
from typing import Any

import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from sb3_decairl.persistence.archive import check_optimizer_fits

from sb3_decairl.persistence.values import schedule_to_json, space_from_json, space_to_json, value_from_json, value_to_json
from sb3_decairl.dec_ppo.dec_ppo import DecPPO

#: PPO constructor arguments that are not hyperparameters of the saved model
_NOT_SAVED = ("self", "policy", "env", "device", "_init_setup_model")
#: constructor arguments stored under another attribute name
_ATTRIBUTE_OF = {"stats_window_size": "_stats_window_size"}
#: schedules (a float, or a callable): stored by their values (persistence.values.schedule_to_json), restored as schedules
_SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")
#: training counters kept so that training goes on from where it stopped
COUNTERS = ("num_timesteps", "_total_timesteps", "_num_timesteps_at_start", "_n_updates", "_episode_num",
            "_current_progress_remaining")


def _constructor_names() -> list[str]:
    return [n for n in inspect.signature(PPO.__init__).parameters if n not in _NOT_SAVED]


def dec_ppo_to_json(model: DecPPO) -> tuple[dict[str, Any], dict[str, Any]]:
    """The generator's state as JSON and as tensors (state dicts).

    Learning-rate and clip-range schedules are stored by their values over training
    (:func:`~sb3_decairl.persistence.values.schedule_to_json`) and come back as schedules; one that is not linear between
    the stored points comes back approximated, with a warning (pass it again through ``custom_objects`` to keep it
    exactly).

    :param model: the DecPPO
    :return: the JSON part (``policy_class``, ``hyperparameters``, ``observation_space``, ``action_space``,
        ``n_envs``, ``counters``, ``ep_info_buffer``) and the tensors (``policy``, ``policy.optimizer``)
    """
    hyper: dict[str, Any] = {}
    approximated = []
    for name in _constructor_names():
        value = getattr(model, _ATTRIBUTE_OF.get(name, name))
        if name in _SCHEDULES and value is not None:
            hyper[name], approximate = schedule_to_json(value, name)
            if approximate:
                approximated.append(name)
        else:
            hyper[name] = value_to_json(value, name)
    if approximated:
        warnings.warn(
            f"{', '.join(approximated)} of the generator: the file keeps the schedule's values at "
            "points of training and restores it linear between them (pass the schedule again with custom_objects= "
            "when loading to keep it exactly)",
            stacklevel=3,
        )
    episodes = []
    for info in model.ep_info_buffer or []:
        episodes.append({k: float(info[k]) for k in ("r", "l", "t") if k in info})
    data = {
        "policy_class": value_to_json(model.policy_class, "policy_class"),
        "hyperparameters": hyper,
        "observation_space": space_to_json(model.observation_space),
        "action_space": space_to_json(model.action_space),
        "n_envs": int(model.n_envs),
        "counters": {name: value_to_json(getattr(model, name), name) for name in COUNTERS},
        "ep_info_buffer": episodes,
    }
    tensors = {"policy": model.policy.state_dict(), "policy.optimizer": model.policy.optimizer.state_dict()}
    return data, tensors


def dec_ppo_from_json(
    data: dict[str, Any],
    tensors: dict[str, Any],
    env: VecEnv | None,
    device: th.device | str = "auto",
    overrides: dict[str, Any] | None = None,
    algo_class: type[DecPPO] = DecPPO,
) -> DecPPO:
    """Rebuild a DecPPO written by :func:`dec_ppo_to_json`.

    :param data: the JSON part
    :param tensors: the state dicts
    :param env: the env to train on (``None``: prediction only; the spaces come from the file)
    :param device: torch device
    :param overrides: values replacing saved ones (SB3's ``custom_objects`` and ``load`` keyword arguments):
        constructor hyperparameters (``learning_rate``, ``target_kl``, ``seed``, ...) or other attributes
    :param algo_class: the DecPPO class to build (a subclass, such as MA-AIRL's generator, takes DecPPO's arguments)
    """
    names = set(_constructor_names())
    saved = data["hyperparameters"]
    unknown = sorted(set(saved) - names)
    if unknown:
        raise ValueError(f"the generator's hyperparameters {unknown} are not arguments of DecPPO on this SB3")
    hyper = {name: value_from_json(value, name) for name, value in saved.items()}
    if "tensorboard_log" in hyper:
        # where learn() writes is the caller's choice, never the file's: pass tensorboard_log= to load to log again
        hyper["tensorboard_log"] = None
    attributes = {}
    for name, value in (overrides or {}).items():
        if name in names:
            hyper[name] = value
        elif name not in ("lr_schedule", "policy_class"):
            attributes[name] = value
    observation_space = space_from_json(data["observation_space"])
    action_space = space_from_json(data["action_space"])
    if env is not None:
        for what, mine, theirs in (("observation", observation_space, env.observation_space),
                                   ("action", action_space, env.action_space)):
            if mine != theirs:
                raise ValueError(f"the env's {what} space {theirs} differs from the saved model's {mine}")
    model = algo_class(value_from_json(data["policy_class"], "policy_class"), env, device=device,
                   _init_setup_model=False, **hyper)
    if env is None:
        model.observation_space, model.action_space = observation_space, action_space
        model.n_envs = int(data["n_envs"])
    for name, value in data["counters"].items():
        if name in COUNTERS:
            setattr(model, name, value_from_json(value, name))
    for name, value in attributes.items():
        setattr(model, name, value)
    model._setup_model()
    if hasattr(model, "match_saved_actors"):  # SuperSuitPPO's generator is SB3's PPO
        model.match_saved_actors(tensors)
    if "policy.optimizer" in tensors:  # torch compares only the number of parameters, not the moments' shapes
        check_optimizer_fits(model.policy.optimizer, tensors["policy.optimizer"])
    model.set_parameters(tensors, exact_match=True, device=device)
    model.ep_info_buffer = deque(data.get("ep_info_buffer", []), maxlen=model._stats_window_size)
    model.ep_success_buffer = deque(maxlen=model._stats_window_size)
    return model
