"""Evaluation with the env's action masks, for SB3's evaluation tools.

On the onion line an action the state's mask forbids ends the episode, so a team evaluated without its masks
(SB3's ``evaluate_policy``, ``EvalCallback``, rl-zoo3's ``enjoy``) scores as if it failed at the first step. The
helpers here find an env's masks and make a model's ``predict`` take them when a loop calls it without.
"""

from __future__ import annotations

from typing import Any

from gymnasium import spaces


def env_has_masks(env: Any) -> bool:
    """Whether ``env`` (a VecEnv) has discrete actions and offers ``action_masks()``."""
    from sb3_contrib.common.maskable.utils import is_masking_supported

    if env is None or not isinstance(getattr(env, "action_space", None), (spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)):
        return False
    if callable(getattr(env, "action_masks", None)):
        return True
    try:
        return bool(is_masking_supported(env))
    except Exception:  # noqa: BLE001 - an env that cannot answer has no masks
        return False


def env_action_masks(env: Any) -> Any:
    """The joint action masks of a VecEnv (its own ``action_masks()`` first, else its envs')."""
    from sb3_contrib.common.maskable.utils import get_action_masks

    direct = getattr(env, "action_masks", None)
    if callable(direct):
        return direct()
    return get_action_masks(env)


def model_takes_masks(model: Any) -> bool:
    """Whether ``model.predict`` takes ``action_masks`` (DecPPO, every trainer, MaskablePPO)."""
    from sb3_decairl.common.predict_signature import accepts_action_masks

    return model is not None and accepts_action_masks(model)


class PredictsWithEnvMasks:
    """``model`` whose ``predict`` passes ``env``'s current action masks when it is called without masks; every other
    attribute is the model's (``save``, ``num_timesteps``, ...).

    :param model: a model whose ``predict`` takes ``action_masks``
    :param env: the VecEnv the caller steps
    """

    def __init__(self, model: Any, env: Any) -> None:
        self.model = model
        self.env = env

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False,
                action_masks: Any = None, **kwargs: Any) -> Any:
        if action_masks is None:
            action_masks = env_action_masks(self.env)
        return self.model.predict(observation, state, episode_start, deterministic, action_masks=action_masks, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


def with_env_action_masks(model: Any, env: Any) -> Any:
    """Make ``model.predict`` pass ``env``'s current action masks when called without masks.

    For loops that step ``env`` and call ``model.predict(obs, ...)`` without masks (the zoo's ``enjoy``
    and ``record_video``). Returns ``model`` unchanged when the env has no masks or the model's
    ``predict`` does not take them.

    :param model: a loaded model (DecPPO, DecAIRL)
    :param env: the VecEnv the loop steps
    """
    if not (env_has_masks(env) and model_takes_masks(model)):
        return model
    predict = model.predict

    def predict_with_masks(observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False,
                           action_masks: Any = None, **kwargs: Any) -> Any:
        if action_masks is None:
            action_masks = env_action_masks(env)
        return predict(observation, state, episode_start, deterministic, action_masks=action_masks, **kwargs)

    model.predict = predict_with_masks
    return model


def evaluate_callbacks_with_masks(callback: Any) -> None:
    """Give every SB3 ``EvalCallback`` in ``callback`` (after its ``init_callback``) a model that evaluates with its
    eval env's action masks, where the eval env has masks and the model it was given takes them.

    SB3's ``EvalCallback`` calls ``evaluate_policy(self.model, ...)``, whose ``predict`` calls pass no masks; sb3-contrib's
    ``MaskableEvalCallback`` with ``use_masking=True`` passes them itself and is left as it is.

    :param callback: a callback or ``CallbackList`` (nested lists are walked)
    """
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback

    if isinstance(callback, CallbackList):
        for inner in callback.callbacks:
            evaluate_callbacks_with_masks(inner)
        return
    if not isinstance(callback, EvalCallback) or getattr(callback, "use_masking", False):
        return
    model = callback.model
    if not isinstance(model, PredictsWithEnvMasks) and env_has_masks(callback.eval_env) and model_takes_masks(model):
        callback.model = PredictsWithEnvMasks(model, callback.eval_env)


def match_eval_normalization(callback: Any) -> None:
    """Give every SB3 ``EvalCallback`` in ``callback`` (after its ``init_callback``) an eval env under a
    ``VecNormalize`` when its model trains under one and the eval env has none (DecAIRL's ``normalize_obs``): SB3 then
    syncs the statistics before each evaluation, where it would otherwise stop on the differing wrappers.

    :param callback: a callback or ``CallbackList`` (nested lists are walked)
    """
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize, unwrap_vec_normalize

    from sb3_decairl.common.raw_terminal_obs import keep_raw_terminal_observations

    if isinstance(callback, CallbackList):
        for inner in callback.callbacks:
            match_eval_normalization(inner)
        return
    if not isinstance(callback, EvalCallback) or callback.model is None:
        return
    training = unwrap_vec_normalize(callback.model.get_env())
    if training is None or unwrap_vec_normalize(callback.eval_env) is not None:
        return
    evaluation = VecNormalize(callback.eval_env, training=False, norm_obs=training.norm_obs, norm_reward=False,
                              clip_obs=training.clip_obs, epsilon=training.epsilon)
    keep_raw_terminal_observations(evaluation)  # the layer DecPPO keeps beneath its own VecNormalize
    callback.eval_env = evaluation
