"""Co-GAIL's latent strategy code ``z``: where it sits in the observation, and the VecEnv wrapper that carries it.

Co-GAIL conditions every actor (and the critic) on ``(s, z)``: ``z`` is drawn once per episode, uniform in
``[-1, 1]^code_size``, and stays constant until the episode ends. :class:`LatentCodeVecEnv` appends it to the
observations of any joint VecEnv, so an unchanged :class:`~sb3_decairl.dec_ppo.DecPPO` with
``actor_obs="global"`` trains on ``(s, z)``.

Where ``z`` lives in the layout (:class:`LatentCodeLayout`): it is appended to the **human's** slice of the global
observation. ``z`` is the human partner's strategy (Co-GAIL's recognition net reads it off the human's action,
``q(z | s, a_human)``, and the robot recovers it from the human at deployment), so it belongs to the human's local
observation; with ``actor_obs="global"`` every actor reads the whole augmented state anyway, so the choice changes no
computation, only the meaning of the slices. In the package's domains the human is the last agent, so the augmented
observation is simply ``[s, z]``; for a human elsewhere in the order ``z`` is inserted right after its slice.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import action_mask_rule, agent_layout_of

#: width of Co-GAIL's latent code (the official code's ``code_size``)
DEFAULT_CODE_SIZE = 2

ArrayLike = np.ndarray | th.Tensor


def default_code_agent(agent_layout: AgentLayout) -> str:
    """The agent whose slice carries ``z``: ``"human"`` when the layout has one, else the last agent."""
    return "human" if "human" in agent_layout.agents else agent_layout.agents[-1]


class LatentCodeLayout:
    """The raw layout, the augmented one (``z`` appended to ``code_agent``'s slice) and the maps between them.

    :param agent_layout: the env's agent layout (global state ``s``)
    :param code_size: width of ``z``
    :param code_agent: the agent whose local observation gets ``z`` (default: :func:`default_code_agent`)
    """

    def __init__(self, agent_layout: AgentLayout, code_size: int = DEFAULT_CODE_SIZE, code_agent: str | None = None) -> None:
        if int(code_size) < 1:
            raise ValueError(f"code_size must be >= 1, got {code_size}")
        code_agent = default_code_agent(agent_layout) if code_agent is None else str(code_agent)
        if code_agent not in agent_layout.agents:
            raise ValueError(f"code_agent {code_agent!r} is not an agent of the layout {agent_layout.agents}")
        self.raw = agent_layout
        self.code_size = int(code_size)
        self.code_agent = code_agent
        self.agent_index = agent_layout.index(code_agent)
        #: position in the augmented observation where ``z`` starts (the end of the code agent's raw slice)
        self.code_start = int(agent_layout.obs_slices[self.agent_index].stop)
        code_space = spaces.Box(-1.0, 1.0, (self.code_size,), dtype=np.float32)
        obs_spaces = list(agent_layout.obs_spaces)
        base = obs_spaces[self.agent_index]
        obs_spaces[self.agent_index] = spaces.Box(
            np.concatenate([base.low, code_space.low]), np.concatenate([base.high, code_space.high]), dtype=np.float32
        )
        self.augmented = AgentLayout(agent_layout.agents, obs_spaces, agent_layout.action_spaces)

    @property
    def code_slice(self) -> slice:
        """Where ``z`` sits in the augmented observation."""
        return slice(self.code_start, self.code_start + self.code_size)

    def add_code(self, obs: ArrayLike, code: ArrayLike) -> ArrayLike:
        """``(s [..., d], z [..., code_size]) -> augmented observation [..., d + code_size]``."""
        self.raw.check_obs(obs, "obs")
        k = self.code_start
        if isinstance(obs, th.Tensor):
            code_t = th.as_tensor(code, dtype=obs.dtype, device=obs.device).expand(*obs.shape[:-1], self.code_size)
            return th.cat([obs[..., :k], code_t, obs[..., k:]], dim=-1)
        obs = np.asarray(obs, dtype=np.float32)
        code = np.broadcast_to(np.asarray(code, dtype=np.float32), (*obs.shape[:-1], self.code_size))
        return np.concatenate([obs[..., :k], code, obs[..., k:]], axis=-1)

    def strip_code(self, obs: ArrayLike) -> ArrayLike:
        """Augmented observation(s) -> the raw global state ``s``."""
        self.augmented.check_obs(obs, "obs")
        keep = np.r_[0 : self.code_start, self.code_slice.stop : self.augmented.global_obs_dim]
        if isinstance(obs, th.Tensor):
            return obs[..., th.as_tensor(keep, device=obs.device)]
        return np.asarray(obs)[..., keep]

    def code_of(self, obs: ArrayLike) -> ArrayLike:
        """The ``z`` part of augmented observation(s)."""
        self.augmented.check_obs(obs, "obs")
        return obs[..., self.code_slice]

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible description (with :meth:`from_dict`)."""
        return {"layout": self.raw.to_dict(), "code_size": self.code_size, "code_agent": self.code_agent}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LatentCodeLayout:
        """Rebuild a :class:`LatentCodeLayout` written by :meth:`to_dict`."""
        return cls(AgentLayout.from_dict(data["layout"]), int(data["code_size"]), str(data["code_agent"]))


def sample_codes(rng: np.random.Generator, n: int, code_size: int) -> np.ndarray:
    """``n`` codes uniform in ``[-1, 1]^code_size`` (float32 ``[n, code_size]``)."""
    return rng.uniform(-1.0, 1.0, size=(int(n), int(code_size))).astype(np.float32)


class LatentCodeVecEnv(VecEnvWrapper):
    """Append a per-episode latent code ``z ~ U[-1, 1]^code_size`` to a joint VecEnv's observations.

    Each copy draws its ``z`` at :meth:`reset` and again whenever its episode ends (the first observation of the
    next episode carries the new ``z``; ``info["terminal_observation"]`` keeps the finished episode's). The codes come
    from a generator seeded by ``seed`` (and re-seeded by :meth:`seed`), so runs repeat. Everything else is the
    wrapped env's: rewards, dones, infos, ``action_masks()`` (masks depend on the state only, so they are forwarded
    unchanged), and ``action_mask_rule`` (applied to the observation with ``z`` stripped).

    :param venv: a joint VecEnv with an ``agent_layout`` (no ``VecNormalize`` inside: DecPPO's raw observations
        would lack ``z``)
    :param code_size: width of ``z``
    :param code_agent: whose local observation carries ``z`` (see :class:`LatentCodeLayout`)
    :param seed: seed of the code generator
    """

    def __init__(self, venv: VecEnv, code_size: int = DEFAULT_CODE_SIZE, code_agent: str | None = None, seed: int | None = None) -> None:
        self.codes_layout = LatentCodeLayout(agent_layout_of(venv), code_size, code_agent)
        #: the layout of the augmented observations (what the policy sees)
        self.agent_layout = self.codes_layout.augmented
        super().__init__(venv, observation_space=self.agent_layout.observation_space)
        self._rng = np.random.default_rng(seed)
        #: the current code of every copy ``[n_envs, code_size]``
        self.codes = sample_codes(self._rng, self.num_envs, self.codes_layout.code_size)

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seed the wrapped env and the code generator (codes are drawn anew at the next reset)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        return self.venv.seed(seed)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.codes = sample_codes(self._rng, self.num_envs, self.codes_layout.code_size)
        return self.codes_layout.add_code(obs, self.codes)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        done_idx = np.flatnonzero(dones)
        if done_idx.size:
            infos = list(infos)
            for i in done_idx:
                terminal = infos[i].get("terminal_observation")
                if terminal is not None:
                    infos[i] = {**infos[i], "terminal_observation": self.codes_layout.add_code(terminal, self.codes[i])}
            self.codes = self.codes.copy()
            self.codes[done_idx] = sample_codes(self._rng, done_idx.size, self.codes_layout.code_size)
        return self.codes_layout.add_code(obs, self.codes), rewards, dones, infos

    @property
    def action_mask_rule(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """The wrapped env's rule from observations to joint masks, on augmented observations (``None`` if none)."""
        rule = action_mask_rule(self.venv)
        if rule is None:
            return None
        strip = self.codes_layout.strip_code
        return lambda obs: rule(strip(np.asarray(obs)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The wrapped env's attributes, except ``agent_layout`` and ``action_mask_rule`` (the augmented ones)."""
        if attr_name in ("agent_layout", "action_mask_rule"):
            return [getattr(self, attr_name) for _ in self._get_indices(indices)]
        return self.venv.get_attr(attr_name, indices)

    def _get_indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]
