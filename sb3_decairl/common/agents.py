"""How a flat global observation and a joint action split into the agents of a Dec-MDP.

The global state of a jointly fully observable Dec-MDP is the concatenation of the agents' local
states; the joint action is the tuple of the agents' actions. :class:`AgentLayout` records, per agent
in a fixed order, which slice of the global observation is its local observation and which part of
the joint action is its own, and converts batched arrays or tensors in both directions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces

from sb3_decairl.common.limits import MAX_ACTIONS, MAX_AGENTS, MAX_OBS_DIM
from sb3_decairl.common.validation import check_bounds, check_int, check_keys, check_names

ArrayOrTensor = TypeVar("ArrayOrTensor", np.ndarray, th.Tensor)


#: The largest number of actions of a Discrete agent a layout description may declare (the action heads and the reward
#: nets' one-hot inputs are this wide; :data:`sb3_decairl.common.limits.MAX_ACTIONS`).
MAX_DISCRETE_N = MAX_ACTIONS


def _box_from_dict(data: Any, name: str) -> spaces.Box:
    """A float32 ``Box`` from ``{"low": [...], "high": [...]}``: same lengths, ``low <= high``, no NaN."""
    check_keys(name, data, ("low", "high"))
    for key in ("low", "high"):
        if isinstance(data[key], (list, tuple)) and len(data[key]) > MAX_OBS_DIM:
            raise ValueError(f"{name}[{key!r}] has {len(data[key])} entries, more than the {MAX_OBS_DIM} a space may have")
    low = check_bounds(f"{name}['low']", data["low"])
    high = check_bounds(f"{name}['high']", data["high"])
    if low.shape != high.shape:
        raise ValueError(f"{name}: low has {low.shape[0]} entries but high has {high.shape[0]}")
    if (low > high).any():
        k = int(np.argmax(low > high))
        raise ValueError(f"{name}: low[{k}] = {low[k]} exceeds high[{k}] = {high[k]}")
    with np.errstate(over="ignore"):
        low32, high32 = low.astype(np.float32), high.astype(np.float32)
    overflow = (np.isinf(low32) & np.isfinite(low)) | (np.isinf(high32) & np.isfinite(high))
    if overflow.any():
        raise ValueError(f"{name}: bound {int(np.argmax(overflow))} does not fit a float32")
    return spaces.Box(low=low32, high=high32, dtype=np.float32)


def _action_space_from_dict(data: Any, name: str) -> spaces.Space:
    """``{"n": k}`` (``Discrete(k)``, ``k`` a positive int, not a float or bool) or a Box description."""
    if isinstance(data, dict) and "n" in data:
        check_keys(name, data, ("n",))
        return spaces.Discrete(check_int(f"{name}['n']", data["n"], minimum=1, maximum=MAX_DISCRETE_N))
    return _box_from_dict(data, name)


def _box_to_dict(space: spaces.Box) -> dict[str, Any]:
    return {"low": space.low.astype(float).tolist(), "high": space.high.astype(float).tolist()}


def _describe_space(data: dict[str, Any]) -> str:
    if "n" in data:
        return f"Discrete({data['n']})"
    return f"Box(low={data['low']}, high={data['high']})"


class AgentLayout:
    """Split and join global observations and joint actions, agent by agent.

    :param agents: agent names in the fixed order used everywhere (global obs, joint action)
    :param obs_spaces: each agent's local observation space, a flat ``Box``, in the order of ``agents``
    :param action_spaces: each agent's action space, all ``Discrete`` or all ``Box``
    """

    def __init__(
        self,
        agents: Sequence[str],
        obs_spaces: Sequence[spaces.Space],
        action_spaces: Sequence[spaces.Space],
    ) -> None:
        agents = check_names("agents", list(agents) if isinstance(agents, Sequence) and not isinstance(agents, str) else agents)
        for name, value in (("obs_spaces", obs_spaces), ("action_spaces", action_spaces)):
            if not isinstance(value, Sequence) or isinstance(value, (str, bytes)):
                raise TypeError(f"{name} must be a list of gymnasium spaces, got {type(value).__name__}")
        if len(obs_spaces) != len(agents) or len(action_spaces) != len(agents):
            raise ValueError(
                f"expected one observation and one action space per agent ({len(agents)} agents), "
                f"got {len(obs_spaces)} observation spaces and {len(action_spaces)} action spaces"
            )
        for name, space in zip(agents, obs_spaces):
            if not isinstance(space, spaces.Box) or len(space.shape) != 1 or space.shape[0] < 1:
                raise TypeError(
                    f"observation space of agent {name!r} must be a flat Box, got {space}; "
                    "flatten it first (gymnasium.spaces.flatten_space)"
                )
        kinds = {type(space) for space in action_spaces}
        if kinds == {spaces.Discrete}:
            self.is_discrete = True
        elif kinds == {spaces.Box}:
            self.is_discrete = False
            for name, space in zip(agents, action_spaces):
                if len(space.shape) != 1 or space.shape[0] < 1:
                    raise TypeError(f"action space of agent {name!r} must be a flat non-empty Box, got shape {space.shape}")
        else:
            described = {name: type(space).__name__ for name, space in zip(agents, action_spaces)}
            raise TypeError(
                "all agents' action spaces must be Discrete, or all must be Box; got " f"{described}. A team whose "
                "agents mix the two (a Box robot beside a Discrete human) is not supported: the joint action is one "
                "MultiDiscrete or one Box space, and the generator's per-agent distributions, the reward net's action "
                "encoding and the demonstration files are built for one kind. Give the discrete agent a Box action "
                "(e.g. its choice's one-hot, decoded by argmax in the env) or the continuous one a discretized "
                "Discrete action"
            )
        for name, space in zip(agents, action_spaces):
            if isinstance(space, spaces.Discrete) and int(space.start) != 0:
                raise ValueError(f"Discrete action space of agent {name!r} must start at 0, got start={space.start}")

        self.agents: list[str] = agents
        self.obs_spaces: list[spaces.Box] = [
            spaces.Box(low=s.low.astype(np.float32), high=s.high.astype(np.float32), dtype=np.float32)
            for s in obs_spaces
        ]
        self.action_spaces: list[spaces.Space] = list(action_spaces)
        self.obs_dims: list[int] = [int(s.shape[0]) for s in self.obs_spaces]
        self.obs_slices: list[slice] = []
        start = 0
        for dim in self.obs_dims:
            self.obs_slices.append(slice(start, start + dim))
            start += dim
        self.global_obs_dim = start
        if self.is_discrete:
            self.action_dims = [int(s.n) for s in self.action_spaces]
            self.action_slices = [slice(i, i + 1) for i in range(self.n_agents)]
            self.joint_action_dim = self.n_agents
        else:
            self.action_dims = [int(s.shape[0]) for s in self.action_spaces]
            self.action_slices = []
            start = 0
            for dim in self.action_dims:
                self.action_slices.append(slice(start, start + dim))
                start += dim
            self.joint_action_dim = start

    # ------------------------------------------------------------------ properties
    @property
    def n_agents(self) -> int:
        """Number of agents."""
        return len(self.agents)

    @property
    def observation_space(self) -> spaces.Box:
        """The global observation space: the agents' local spaces concatenated."""
        return spaces.Box(
            low=np.concatenate([s.low for s in self.obs_spaces]),
            high=np.concatenate([s.high for s in self.obs_spaces]),
            dtype=np.float32,
        )

    @property
    def action_space(self) -> spaces.Space:
        """The joint action space: ``MultiDiscrete`` for discrete agents, a concatenated ``Box`` otherwise."""
        if self.is_discrete:
            return spaces.MultiDiscrete(np.array(self.action_dims, dtype=np.int64))
        return spaces.Box(
            low=np.concatenate([s.low for s in self.action_spaces]).astype(np.float32),
            high=np.concatenate([s.high for s in self.action_spaces]).astype(np.float32),
            dtype=np.float32,
        )

    @property
    def one_hot_action_dim(self) -> int:
        """Width of the joint action as a reward-net input (one-hot per discrete agent)."""
        return int(sum(self.action_dims))

    def index(self, agent: str | int) -> int:
        """Position of ``agent`` (a name or an index) in the layout."""
        if isinstance(agent, (int, np.integer)):
            if not 0 <= int(agent) < self.n_agents:
                raise ValueError(f"agent index {agent} out of range for {self.n_agents} agents {self.agents}")
            return int(agent)
        if agent not in self.agents:
            raise ValueError(f"unknown agent {agent!r}; the layout has {self.agents}")
        return self.agents.index(agent)

    # ------------------------------------------------------------------ validation
    def check_obs(self, obs: np.ndarray | th.Tensor, name: str = "obs") -> None:
        """Raise ``ValueError`` unless ``obs`` is a (batch of) global observation(s)."""
        if obs.shape[-1:] != (self.global_obs_dim,):
            raise ValueError(
                f"{name} must have last dimension {self.global_obs_dim} (global state of agents {self.agents} "
                f"with local sizes {self.obs_dims}), got shape {tuple(obs.shape)}"
            )

    def check_actions(self, actions: np.ndarray | th.Tensor, name: str = "actions") -> None:
        """Raise ``ValueError`` unless ``actions`` is a (batch of) joint action(s)."""
        if actions.shape[-1:] != (self.joint_action_dim,):
            raise ValueError(
                f"{name} must have last dimension {self.joint_action_dim} (joint action of agents {self.agents}), "
                f"got shape {tuple(actions.shape)}"
            )

    # ------------------------------------------------------------------ split / join
    def split_obs(self, obs: ArrayOrTensor) -> list[ArrayOrTensor]:
        """Global observation(s) ``[..., global_obs_dim]`` -> list of local observations per agent."""
        self.check_obs(obs)
        return [obs[..., s] for s in self.obs_slices]

    def local_obs(self, obs: ArrayOrTensor, agent: str | int) -> ArrayOrTensor:
        """The local observation(s) of one agent."""
        self.check_obs(obs)
        return obs[..., self.obs_slices[self.index(agent)]]

    def split_actions(self, actions: ArrayOrTensor) -> list[ArrayOrTensor]:
        """Joint action(s) ``[..., joint_action_dim]`` -> list of per-agent actions.

        Discrete agents get integer actions of shape ``[...]``; Box agents get ``[..., action_dim]``.
        """
        self.check_actions(actions)
        if self.is_discrete:
            return [actions[..., i] for i in range(self.n_agents)]
        return [actions[..., s] for s in self.action_slices]

    def join_actions(self, agent_actions: Sequence[ArrayOrTensor]) -> ArrayOrTensor:
        """List of per-agent actions -> joint action(s)."""
        if len(agent_actions) != self.n_agents:
            raise ValueError(f"expected actions of {self.n_agents} agents {self.agents}, got {len(agent_actions)}")
        if self.is_discrete:
            if isinstance(agent_actions[0], th.Tensor):
                return th.stack(list(agent_actions), dim=-1)
            return np.stack([np.asarray(a) for a in agent_actions], axis=-1)
        self._check_parts(agent_actions, self.action_dims, "agent_actions")
        if isinstance(agent_actions[0], th.Tensor):
            return th.cat(list(agent_actions), dim=-1)
        return np.concatenate([np.asarray(a, dtype=np.float32) for a in agent_actions], axis=-1)

    def actions_allowed(self, masks: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Whether each agent's Discrete action is allowed by its joint mask: bool ``[B, n_agents]``.

        :param masks: joint masks ``[B, sum_i n_i]`` (the agents' masks concatenated)
        :param actions: joint actions ``[B, n_agents]``, each within its agent's range
        """
        offsets = np.concatenate([[0], np.cumsum(self.action_dims)[:-1]]).astype(np.int64)
        return np.take_along_axis(np.asarray(masks, dtype=bool), np.asarray(actions, dtype=np.int64) + offsets, axis=1)

    def one_hot_actions(self, actions: th.Tensor) -> th.Tensor:
        """Joint actions as reward-net input: one-hot per discrete agent, concatenated; Box actions unchanged."""
        self.check_actions(actions)
        if not self.is_discrete:
            return actions.float()
        parts = [
            th.nn.functional.one_hot(actions[..., i].long(), num_classes=n).float()
            for i, n in enumerate(self.action_dims)
        ]
        return th.cat(parts, dim=-1)

    def _check_parts(self, parts: Sequence[Any], dims: Sequence[int], name: str) -> None:
        if len(parts) != self.n_agents:
            raise ValueError(f"{name} must have one entry per agent {self.agents}, got {len(parts)}")
        for agent, part, dim in zip(self.agents, parts, dims):
            if part.shape[-1:] != (dim,):
                raise ValueError(f"{name} of agent {agent!r} must have last dimension {dim}, got {tuple(part.shape)}")

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict[str, Any]:
        """A JSON-compatible description, enough to rebuild the layout with :meth:`from_dict`."""
        if self.is_discrete:
            acts: list[Any] = [{"n": int(s.n)} for s in self.action_spaces]
        else:
            acts = [_box_to_dict(s) for s in self.action_spaces]
        return {
            "agents": list(self.agents),
            "obs_spaces": [_box_to_dict(s) for s in self.obs_spaces],
            "action_spaces": acts,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AgentLayout:
        """Rebuild a layout written by :meth:`to_dict`, exactly: nothing is coerced.

        ``agents`` must be a list of distinct non-empty strings (a string is not split into letters); each
        observation space ``{"low": [...], "high": [...]}`` with lists of numbers of one length, ``low <= high``;
        each action space ``{"n": k}`` with ``k`` a positive ``int`` (not ``6.7``, ``6.0``, ``true`` or
        ``Infinity``) or a Box description; no other keys.

        :raises TypeError, ValueError: naming the offending field, with what was expected and what was found
        """
        check_keys("agent layout", data, ("agents", "obs_spaces", "action_spaces"))
        if isinstance(data["agents"], (list, tuple)) and len(data["agents"]) > MAX_AGENTS:
            raise ValueError(f"agent layout['agents'] names {len(data['agents'])} agents, more than {MAX_AGENTS}")
        agents = check_names("agent layout['agents']", data["agents"])
        for key in ("obs_spaces", "action_spaces"):
            if not isinstance(data[key], list):
                raise TypeError(f"agent layout[{key!r}] must be a list, got {type(data[key]).__name__}")
            if len(data[key]) != len(agents):
                raise ValueError(
                    f"agent layout[{key!r}] must have one entry per agent {agents}, got {len(data[key])} entries"
                )
        obs_spaces = [_box_from_dict(o, f"agent layout['obs_spaces'][{k}]") for k, o in enumerate(data["obs_spaces"])]
        action_spaces = [
            _action_space_from_dict(a, f"agent layout['action_spaces'][{k}]") for k, a in enumerate(data["action_spaces"])
        ]
        obs_width = sum(int(space.shape[0]) for space in obs_spaces)
        if obs_width > MAX_OBS_DIM:
            raise ValueError(f"agent layout['obs_spaces'] describe a global observation of {obs_width} numbers, more "
                             f"than {MAX_OBS_DIM}")
        action_width = sum(int(space.n) if isinstance(space, spaces.Discrete) else int(space.shape[0]) for space in action_spaces)
        if action_width > MAX_ACTIONS:
            raise ValueError(f"agent layout['action_spaces'] describe a joint action of width {action_width}, more than "
                             f"{MAX_ACTIONS}")
        return cls(agents, obs_spaces, action_spaces)

    def difference(self, other: AgentLayout) -> str | None:
        """How ``other`` differs from this layout, in words (``None`` when they are equal): the agents or their
        order, or the first agent whose observation or action space differs."""
        if not isinstance(other, AgentLayout):
            return f"expected an AgentLayout, got {type(other).__name__}"
        if self == other:
            return None
        if other.agents != self.agents:
            order = " (the same agents in another order)" if sorted(other.agents) == sorted(self.agents) else ""
            return f"agents {other.agents} instead of {self.agents}{order}"
        mine, theirs = self.to_dict(), other.to_dict()
        for key, label in (("obs_spaces", "observation space"), ("action_spaces", "action space")):
            for agent, a, b in zip(self.agents, mine[key], theirs[key]):
                if a != b:
                    return f"the {label} of agent {agent!r} is {_describe_space(b)} instead of {_describe_space(a)}"
        return f"{other} instead of {self}"

    def __getstate__(self) -> dict[str, Any]:
        return self.to_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(AgentLayout.from_dict(state).__dict__)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AgentLayout) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(tuple(self.agents))

    def __repr__(self) -> str:
        kind = "Discrete" if self.is_discrete else "Box"
        return f"AgentLayout(agents={self.agents}, obs_dims={self.obs_dims}, {kind} action_dims={self.action_dims})"
