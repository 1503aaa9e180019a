"""The batched onion-sorting VecEnv: ``n_envs`` copies of the joint env stepped together as numpy arrays."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_decairl.common.env_rules import ActionMaskRule
from sb3_decairl.common.joint_env import layout_of_parallel_env
from sb3_decairl.envs.onion.model import (
    EEF_LOCATIONS,
    INTERACTION,
    JOINT_MASK,
    joint_action_masks,
    JOINT_OBS,
    JOINT_REWARD,
    LOCAL_FIRST,
    LOCAL_P_FIRST,
    LOCAL_SECOND,
    LOCAL_VALID,
    N_ACTIONS,
    N_COMBOS,
    NOOP,
    ONION_LOCATIONS,
    PREDICTIONS,
    SINK,
    START_COMBOS,
    counter_uniforms,
    decode_joint,
    episode_streams,
    key_from_generator,
)
from sb3_decairl.envs.onion.render import render_rgb
from sb3_decairl.envs.onion.env import _AGENT_DRAWS, OnionSortingEnv


class OnionSortingVecEnv(VecEnv, ActionMaskRule):
    """``n_envs`` copies of the joint onion-sorting env (reference mode) stepped together as numpy arrays.

    Behaves like ``DummyVecEnv([lambda: Monitor(make_joint_onion_sorting_env(**env_kwargs))] * n_envs)``:
    copy ``i`` seeded ``s`` draws exactly the random numbers of the single env seeded ``s``, so given the
    same actions the trajectories are identical. Done copies reset automatically; their infos hold
    ``"terminal_observation"``, ``"episode"`` (``{"r", "l", "t"}`` as SB3's ``Monitor`` writes) and, for
    every copy, ``"TimeLimit.truncated"``. Per-agent infos are not built (too slow); the facts of the
    last step are arrays instead: :attr:`last_interaction`, :attr:`last_adverse`, :attr:`last_invalid`.
    Joint action masks: :meth:`action_masks` (bool ``[n_envs, 12]``), also through
    ``env_method("action_masks")`` as sb3-contrib's ``get_action_masks`` expects.

    :param n_envs: number of copies
    :param seed: seed of the first reset (copy ``i`` gets ``seed + i``); ``None``: fresh entropy
    :param env_kwargs: :class:`OnionSortingEnv` arguments; ``mode`` must be ``"reference"``,
        ``invalid_action`` ``"sink"``
    """

    def __init__(self, n_envs: int, seed: int | None = None, **env_kwargs: Any) -> None:
        if int(n_envs) < 1:
            raise ValueError(f"n_envs must be at least 1, got {n_envs}")
        template = OnionSortingEnv(**env_kwargs)
        if template.mode != "reference":
            raise ValueError(f"OnionSortingVecEnv supports mode='reference' only, got mode={template.mode!r}")
        if template.invalid_action != "sink":
            raise ValueError(f"OnionSortingVecEnv supports invalid_action='sink' only, got {template.invalid_action!r}")
        self.env_kwargs = dict(env_kwargs)
        self.max_steps = template.max_steps
        self.terminate_on_negative_reward = template.terminate_on_negative_reward
        self.render_mode = template.render_mode
        self.agent_layout = layout_of_parallel_env(template)
        n = int(n_envs)
        super().__init__(n, self.agent_layout.observation_space, self.agent_layout.action_space)
        self._keys = np.zeros(n, dtype=np.uint64)
        self._episodes = np.zeros(n, dtype=np.uint64)
        self._streams = np.zeros(n, dtype=np.uint64)
        self._keyed = np.zeros(n, dtype=bool)
        self._cr = np.zeros(n, dtype=np.int64)
        self._ch = np.zeros(n, dtype=np.int64)
        self._sink = np.zeros(n, dtype=bool)
        self._t = np.zeros(n, dtype=np.int64)
        self._ep_ret = np.zeros(n)
        self._ep_len = np.zeros(n, dtype=np.int64)
        self._actions = np.zeros((n, 2), dtype=np.int64)
        self.last_interaction = np.zeros(n, dtype=bool)
        self.last_adverse = np.zeros(n, dtype=bool)
        self.last_invalid = np.zeros(n, dtype=bool)
        self.t_start = time.time()
        self._flat_valid = LOCAL_VALID.reshape(-1)
        self._flat_p = LOCAL_P_FIRST.reshape(-1)
        self._flat_first = LOCAL_FIRST.reshape(-1)
        self._flat_second = LOCAL_SECOND.reshape(-1)
        self._flat_reward = JOINT_REWARD.reshape(-1).astype(np.float32)
        self._flat_inter = INTERACTION.reshape(-1)
        self._started = False
        if seed is not None:
            self.seed(seed)

    # ------------------------------------------------------------------ core
    def _new_episodes(self, idx: np.ndarray) -> None:
        """Start new episodes in copies ``idx`` (keys and episode counters already set)."""
        self._streams[idx] = episode_streams(self._keys[idx], self._episodes[idx])
        u = counter_uniforms(self._streams[idx], np.zeros(idx.size), _AGENT_DRAWS)
        starts = START_COMBOS[(u * len(START_COMBOS)).astype(np.int64)]
        self._cr[idx], self._ch[idx] = starts[:, 0], starts[:, 1]
        self._sink[idx] = False
        self._t[idx] = 0
        self._ep_ret[idx] = 0.0
        self._ep_len[idx] = 0

    def reset(self) -> np.ndarray:
        for i, seed in enumerate(self._seeds):
            if seed is not None or not self._keyed[i]:
                self._keys[i] = key_from_generator(seeding.np_random(seed)[0])
                self._episodes[i] = 0
                self._keyed[i] = True
            elif self._started:
                self._episodes[i] += 1
        self._started = True
        self._new_episodes(np.arange(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self.last_interaction[:] = self._flat_inter[self._cr * N_COMBOS + self._ch]
        self.last_adverse[:] = False
        self.last_invalid[:] = False
        return JOINT_OBS[self._cr * N_COMBOS + self._ch]

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2) (joint actions of {self.num_envs} copies), got {actions.shape}")
        if actions.min(initial=0) < 0 or actions.max(initial=0) >= N_ACTIONS:
            raise ValueError(f"actions must lie in [0, {N_ACTIONS}), got values in [{actions.min()}, {actions.max()}]")
        self._actions = actions.astype(np.int64, copy=False)

    def step_wait(self) -> VecEnvStepReturn:
        if not self._started:
            raise ValueError("call reset() before step()")
        a_r, a_h = self._actions[:, 0], self._actions[:, 1]
        ir, ih = self._cr * N_ACTIONS + a_r, self._ch * N_ACTIONS + a_h
        s = self._cr * N_COMBOS + self._ch
        valid = self._flat_valid[ir] & self._flat_valid[ih]
        self._t += 1
        u = counter_uniforms(self._streams, self._t, _AGENT_DRAWS)
        self._cr = np.where(u[:, 0] < self._flat_p[ir], self._flat_first[ir], self._flat_second[ir])
        self._ch = np.where(u[:, 1] < self._flat_p[ih], self._flat_first[ih], self._flat_second[ih])
        rewards = self._flat_reward[s * (N_ACTIONS * N_ACTIONS) + a_r * N_ACTIONS + a_h]
        was_inter = self._flat_inter[s]
        self.last_adverse = was_inter & (a_r != NOOP) & (a_h != NOOP) & valid
        self.last_invalid = ~valid
        new_s = np.where(valid, self._cr * N_COMBOS + self._ch, SINK)
        obs = JOINT_OBS[new_s]
        self.last_interaction = self._flat_inter[np.minimum(new_s, SINK - 1)] & valid
        terminated = ~valid
        if self.terminate_on_negative_reward:
            terminated |= rewards < 0
        truncated = ~terminated & (self._t >= self.max_steps)
        dones = terminated | truncated
        self._ep_ret += rewards
        self._ep_len += 1
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        done_idx = np.flatnonzero(dones)
        if done_idx.size:
            self._finish_episodes(done_idx, obs, truncated, infos)
        return obs, rewards, dones, infos

    def _finish_episodes(self, idx: np.ndarray, obs: np.ndarray, truncated: np.ndarray, infos: list[dict[str, Any]]) -> None:
        elapsed = round(time.time() - self.t_start, 6)
        terminal = obs[idx]
        returns = np.round(self._ep_ret[idx], 6).tolist()
        lengths = self._ep_len[idx].tolist()
        truncs = truncated[idx].tolist()
        for j, i in enumerate(idx.tolist()):
            infos[i] = {
                "TimeLimit.truncated": truncs[j],
                "terminal_observation": terminal[j],
                "episode": {"r": returns[j], "l": lengths[j], "t": elapsed},
            }
        self._episodes[idx] += 1
        self._new_episodes(idx)
        obs[idx] = JOINT_OBS[self._cr[idx] * N_COMBOS + self._ch[idx]]

    # ------------------------------------------------------------------ masks, views
    #: global obs -> joint masks (:class:`~sb3_decairl.common.env_rules.ActionMaskRule`), as
    #: :attr:`OnionSortingEnv.action_mask_rule`
    action_mask_rule = staticmethod(joint_action_masks)

    def joint_state_indices(self) -> np.ndarray:
        """Current joint state index of every copy ``[n_envs]``."""
        return self._cr * N_COMBOS + self._ch

    def action_masks(self) -> np.ndarray:
        """Joint action masks of all copies, bool ``[n_envs, 12]`` (robot's 6, then the human's 6)."""
        return JOINT_MASK[self.joint_state_indices()]

    def _copy_action_masks(self, index: int) -> np.ndarray:
        return JOINT_MASK[self._cr[index] * N_COMBOS + self._ch[index]].copy()

    def _copy_render(self, index: int) -> str | np.ndarray | None:
        s = int(self._cr[index] * N_COMBOS + self._ch[index])
        if self.render_mode == "ansi":
            (ro, re, rp, flag), (ho, he, hp, _) = decode_joint(s)
            return (
                f"t={int(self._t[index])} robot: onion={ONION_LOCATIONS[ro]} eef={EEF_LOCATIONS[re]} pred={PREDICTIONS[rp]} | "
                f"human: onion={ONION_LOCATIONS[ho]} eef={EEF_LOCATIONS[he]} pred={PREDICTIONS[hp]} | interaction={flag}"
            )
        if self.render_mode == "rgb_array":
            return render_rgb(s)
        return None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            gym.logger.warn(f"get_images() needs render_mode='rgb_array', got {self.render_mode!r}")
            return [None for _ in range(self.num_envs)]
        return [render_rgb(int(s)) for s in self.joint_state_indices()]

    # ------------------------------------------------------------------ VecEnv plumbing
    _METHODS = {"action_masks": "_copy_action_masks", "render": "_copy_render"}

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute values per copy: the shared attributes of this VecEnv, or per-copy methods."""
        idx = self._get_indices(indices)
        if attr_name in self._METHODS:
            method = getattr(self, self._METHODS[attr_name])
            return [partial(method, i) for i in idx]
        if attr_name.startswith("_") or not hasattr(self, attr_name):
            raise AttributeError(f"OnionSortingVecEnv copies have no attribute {attr_name!r}")
        value = getattr(self, attr_name)
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set a shared attribute (all copies share it, so ``indices`` must cover every copy)."""
        if len(self._get_indices(indices)) != self.num_envs:
            raise ValueError(f"OnionSortingVecEnv attributes are shared by all copies; cannot set {attr_name!r} for indices={indices}")
        if attr_name.startswith("_") or attr_name in self._METHODS:
            raise AttributeError(f"attribute {attr_name!r} of OnionSortingVecEnv cannot be set")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        """Call a per-copy method: ``"action_masks"`` or ``"render"``."""
        if method_name not in self._METHODS:
            raise AttributeError(f"OnionSortingVecEnv copies have no method {method_name!r}; available: {sorted(self._METHODS)}")
        method = getattr(self, self._METHODS[method_name])
        return [method(i, *method_args, **method_kwargs) for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """True only for ``Monitor``: the copies record episode statistics as ``Monitor`` does."""
        return [issubclass(Monitor, wrapper_class) for _ in self._get_indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def close(self) -> None:
        """Nothing to release."""
