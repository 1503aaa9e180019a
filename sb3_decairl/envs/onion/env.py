"""The human-robot line-sorting Dec-MDP of the paper (section 4.2), docs/design.md, 5.1.

- :class:`OnionSortingEnv`: the PettingZoo parallel env (agents ``["robot", "human"]``), in
  ``"reference"`` mode (the rules of docs/design.md, 5.1) or ``"batch"`` mode (sessions of N onions with hidden
  quality, for team precision and recall).
- :func:`make_joint_onion_sorting_env`: its :class:`~sb3_decairl.common.joint_env.JointEnv`
  (registered as ``sb3_decairl/OnionSorting-v0``).
- :class:`~sb3_decairl.envs.onion.vec_env.OnionSortingVecEnv` (its own module): an SB3 ``VecEnv`` of the joint env, all copies stepped as numpy arrays.
- :class:`~sb3_decairl.envs.onion.model.OnionSortingExpert` and the tabular model (re-exported from
  :mod:`sb3_decairl.envs.onion.model`).
- :func:`perceive_global_state`: the deployment perception noise on the other agent's variables.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo.utils.env import ParallelEnv

from sb3_decairl.common.env_rules import ActionMaskRule
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.common.perception import as_generator, check_probability, mislabel_one_hot
from sb3_decairl.envs.onion.render import render_rgb
from sb3_decairl.envs.onion.model import (
    ACTIONS,
    AGENTS,
    BAD,
    BATCH_START_COMBOS,
    COMBO_INDEX,
    COMBOS,
    DETECT,
    E_FRONT,
    E_HOME,
    EEF_LOCATIONS,
    GLOBAL_OBS_DIM,
    GOOD,
    INSPECT,
    INTERACTION,
    JOINT_MASK,
    joint_action_masks,
    JOINT_OBS,
    JOINT_REWARD,
    LOCAL_FIRST,
    LOCAL_OBS,
    LOCAL_OBS_DIM,
    LOCAL_P_FIRST,
    LOCAL_SECOND,
    LOCAL_VALID,
    N_ACTIONS,
    N_COMBOS,
    NOOP,
    O_CONVEYOR,
    O_FRONT,
    ONION_LOCATIONS,
    P_BLEMISHED,
    P_REPORT_BAD_GIVEN_BLEMISHED,
    P_REPORT_BAD_GIVEN_GOOD,
    PLACE_BIN,
    PLACE_CONVEYOR,
    PREDICTIONS,
    SINK,
    SINK_LOCAL_OBS,
    START_COMBOS,
    OnionSortingExpert,
    all_joint_combinations,
    counter_uniforms,
    decode_global_obs,
    decode_joint,
    decode_local,
    encode_joint,
    encode_local,
    episode_streams,
    key_from_generator,
    reachable_joint_state_indices,
    reachable_joint_states,
    valid_joint_states,
    valid_local_states,
    value_iteration,
)

__all__ = [
    "OnionSortingEnv",
    "OnionSortingExpert",
    "make_joint_onion_sorting_env",
    "perceive_global_state",
    "render_rgb",
    "all_joint_combinations",
    "valid_local_states",
    "valid_joint_states",
    "reachable_joint_states",
    "reachable_joint_state_indices",
    "encode_local",
    "decode_local",
    "encode_joint",
    "decode_joint",
    "decode_global_obs",
    "value_iteration",
]

MODES = ("reference", "batch")
INVALID_ACTION_MODES = ("sink", "raise")
RENDER_MODES = ("ansi", "rgb_array")
#: default episode length: 100 steps in reference mode, ``BATCH_STEPS_PER_ONION * n_onions`` in batch mode
DEFAULT_MAX_STEPS = 100
BATCH_STEPS_PER_ONION = 20
#: draw 0 of each step for the robot, draw 2 for the human (reference mode and start states)
_AGENT_DRAWS = np.array([0, 2], dtype=np.uint64)
_ALL_DRAWS = np.arange(4, dtype=np.uint64)
_NO_DRAWS = np.zeros(4)


def _check_env_kwargs(
    max_steps: int | None, mode: str, n_onions: int, invalid_action: str, inspection_accuracy: float, render_mode: str | None
) -> int:
    """Validate the constructor arguments; return the effective ``max_steps``."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if invalid_action not in INVALID_ACTION_MODES:
        raise ValueError(f"invalid_action must be one of {INVALID_ACTION_MODES}, got {invalid_action!r}")
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}")
    if int(n_onions) < 1:
        raise ValueError(f"n_onions must be at least 1, got {n_onions}")
    check_probability(inspection_accuracy, "inspection_accuracy")
    if max_steps is None:
        return DEFAULT_MAX_STEPS if mode == "reference" else BATCH_STEPS_PER_ONION * int(n_onions)
    if int(max_steps) < 1:
        raise ValueError(f"max_steps must be at least 1, got {max_steps}")
    return int(max_steps)


class OnionSortingEnv(ParallelEnv, ActionMaskRule):
    """Two sorters, ``"robot"`` and ``"human"``, sort onions on a conveyor (PettingZoo parallel API).

    Each agent observes its own local state, one-hot coded: onion location (4), end-effector location
    (4), prediction (3), interaction flag (2), ``Box(0, 1, (13,), float32)``; actions ``Discrete(6)``:
    0 noop, 1 detect, 2 pick, 3 inspect, 4 place on conveyor, 5 place in bin. The rules (valid actions,
    transitions, interaction flag, the common reward, episode end) are those of docs/design.md, 5.1 and live in
    :mod:`sb3_decairl.envs.onion.model`.

    Both agents get the same reward. The episode ends (all agents terminated) on a negative step reward
    or an invalid action, the latter with the all-ones sink observation for both agents and reward 0; it
    is truncated after ``max_steps``. Action masks are always available: :meth:`action_mask` and
    ``infos[agent]["action_mask"]``. Infos also hold ``"interaction"`` (flag of the new state),
    ``"adverse"`` (the previous state was an interaction state and both agents acted), ``"invalid"``
    (the joint action was invalid) and ``"step"``; in batch mode ``"tp"``, ``"fp"``, ``"tn"``, ``"fn"``,
    ``"onions_sorted"`` and ``"onions_left"`` (not yet taken from the conveyor).

    Batch mode: an episode is a session of ``n_onions`` onions, each blemished with probability 0.54
    (hidden). Detect takes the next onion and reports it bad with p=2/3 if blemished and 0.087 if good
    (bad with p=0.40002 overall); inspection reveals its true quality with probability
    ``inspection_accuracy``. Placing an onion counts it: blemished in bin TP, good in bin FP, good on
    the conveyor TN, blemished on the conveyor FN. Both agents start with no onion (eef uniform over
    bin, front, home); detect with no onion left leaves the state unchanged; the episode terminates
    once all onions are sorted. Default ``max_steps`` there is ``20 * n_onions``.

    Random draws come from ``self.np_random`` (seeded by ``reset(seed=...)``), through a counter-based
    stream (:func:`~sb3_decairl.envs.onion.model.counter_uniforms`) so that :class:`OnionSortingVecEnv`
    reproduces this env exactly.

    :param max_steps: episode length (truncation); ``None``: 100 (reference) or ``20 * n_onions`` (batch)
    :param mode: ``"reference"`` or ``"batch"``
    :param n_onions: onions per session (batch mode)
    :param invalid_action: ``"sink"`` (end the episode in the sink state, docs/design.md, 5.1) or ``"raise"``
        (``ValueError``)
    :param inspection_accuracy: probability that inspection reveals the true quality (batch mode)
    :param terminate_on_negative_reward: end the episode on a negative step reward (docs/design.md, 5.1: yes)
    :param render_mode: ``None``, ``"ansi"`` (a one-line string) or ``"rgb_array"`` (an HxWx3 picture)
    """

    metadata = {"name": "onion_sorting_v0", "render_modes": list(RENDER_MODES), "render_fps": 4, "is_parallelizable": True}
    #: global obs -> joint masks (:class:`~sb3_decairl.common.env_rules.ActionMaskRule`; the discriminator uses it for
    #: demonstrations recorded without masks)
    action_mask_rule = staticmethod(joint_action_masks)

    def __init__(
        self,
        max_steps: int | None = None,
        mode: str = "reference",
        n_onions: int = 10,
        invalid_action: str = "sink",
        inspection_accuracy: float = 1.0,
        terminate_on_negative_reward: bool = True,
        render_mode: str | None = None,
    ) -> None:
        self.max_steps = _check_env_kwargs(max_steps, mode, n_onions, invalid_action, inspection_accuracy, render_mode)
        self.mode = mode
        self.n_onions = int(n_onions)
        self.invalid_action = invalid_action
        self.inspection_accuracy = float(inspection_accuracy)
        self.terminate_on_negative_reward = bool(terminate_on_negative_reward)
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._obs_space = spaces.Box(0.0, 1.0, (LOCAL_OBS_DIM,), np.float32)
        self._act_space = spaces.Discrete(N_ACTIONS)
        self.np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None
        self._key: int | None = None
        self._episode = 0
        self._stream = np.zeros(1, dtype=np.uint64)
        self._combos: list[int] | None = None
        self._sink = False
        self._t = 0
        self._last_reward = 0.0
        self._last_actions: tuple[int, int] | None = None
        self._counts = {"tp": 0, "fp": 0, "tn": 0, "fn": 0}
        self._onions_left = 0
        self._blemished = [False, False]

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Box:
        self._agent_index(agent)
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Discrete:
        self._agent_index(agent)
        return self._act_space

    def _agent_index(self, agent: str) -> int:
        if agent not in AGENTS:
            raise ValueError(f"agent must be one of {list(AGENTS)}, got {agent!r}")
        return AGENTS.index(agent)

    # ------------------------------------------------------------------ state views
    @property
    def joint_state_index(self) -> int:
        """Index of the current joint state (256 for the sink); see :mod:`sb3_decairl.envs.onion.model`."""
        if self._combos is None:
            raise ValueError("the env has no state yet; call reset() first")
        return SINK if self._sink else self._combos[0] * N_COMBOS + self._combos[1]

    @property
    def interaction(self) -> bool:
        """The interaction flag of the current state (False in the sink)."""
        s = self.joint_state_index
        return False if s == SINK else bool(INTERACTION[divmod(s, N_COMBOS)])

    def set_state(self, robot: Sequence[int], human: Sequence[int]) -> dict[str, np.ndarray]:
        """Put the running episode in a chosen state (tests, evaluation from given states).

        :param robot: the robot's ``(onion, eef, prediction)``
        :param human: the human's ``(onion, eef, prediction)``
        :return: the new local observations (in batch mode the hidden qualities are left as they are)
        """
        if not self.agents:
            raise ValueError("set_state() needs a running episode; call reset() first")
        self._combos = list(divmod(encode_joint(tuple(robot), tuple(human)), N_COMBOS))
        self._sink = False
        return {a: self._local_obs(k) for k, a in enumerate(AGENTS)}

    def action_mask(self, agent: str) -> np.ndarray:
        """Valid actions of ``agent`` in the current state (``[6]``, 1 valid, 0 not); only noop in the sink.

        ``np.int8``, PettingZoo's and gymnasium's convention: ``action_space(agent).sample(mask)`` takes it as is.
        """
        k = self._agent_index(agent)
        s = self.joint_state_index
        return JOINT_MASK[s, k * N_ACTIONS : (k + 1) * N_ACTIONS].astype(np.int8)

    def state(self) -> np.ndarray:
        """The global state: both local observations concatenated, ``[26]`` float32."""
        return JOINT_OBS[self.joint_state_index].copy()

    def _local_obs(self, k: int) -> np.ndarray:
        if self._sink:
            return SINK_LOCAL_OBS.copy()
        return LOCAL_OBS[self._combos[k], int(self.interaction)].copy()  # type: ignore[index]

    def _infos(self, adverse: bool = False, invalid: bool = False) -> dict[str, dict[str, Any]]:
        facts: dict[str, Any] = {"interaction": self.interaction, "adverse": adverse, "invalid": invalid, "step": self._t}
        if self.mode == "batch":
            facts.update(self._counts, onions_sorted=sum(self._counts.values()), onions_left=self._onions_left)
        return {a: {**facts, "action_mask": self.action_mask(a)} for a in AGENTS}

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
            self._key = key_from_generator(self.np_random)
            self._episode = 0
        else:
            self._episode += 1
        self._stream = episode_streams(np.array([self._key], dtype=np.uint64), np.array([self._episode]))
        u = counter_uniforms(self._stream, np.zeros(1), _AGENT_DRAWS)[0]
        starts = START_COMBOS if self.mode == "reference" else BATCH_START_COMBOS
        self._combos = [int(starts[int(x * len(starts))]) for x in u]
        self._sink = False
        self._t = 0
        self._last_reward = 0.0
        self._last_actions = None
        self._counts = {"tp": 0, "fp": 0, "tn": 0, "fn": 0}
        self._onions_left = self.n_onions
        self._blemished = [False, False]
        self.agents = list(self.possible_agents)
        return {a: self._local_obs(k) for k, a in enumerate(AGENTS)}, self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ValueError("the episode is over; call reset() before step()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions must hold an action for every live agent {self.agents}, missing {missing}")
        acts = []
        for agent in AGENTS:
            a = actions[agent]
            if not isinstance(a, (int, np.integer)) or not 0 <= a < N_ACTIONS:
                raise ValueError(f"action of agent {agent!r} must be an integer in [0, {N_ACTIONS}), got {a!r}")
            acts.append(int(a))
        a_r, a_h = acts
        c_r, c_h = self._combos  # type: ignore[misc]
        self._t += 1
        self._last_actions = (a_r, a_h)
        valid = bool(LOCAL_VALID[c_r, a_r] and LOCAL_VALID[c_h, a_h])
        if not valid:
            if self.invalid_action == "raise":
                bad = {a: ACTIONS[x] for a, x, c in zip(AGENTS, acts, self._combos) if not LOCAL_VALID[c, x]}  # type: ignore[arg-type]
                raise ValueError(f"invalid actions {bad} in state {decode_joint(self.joint_state_index)}")
            return self._end_in_sink()
        was_interaction = bool(INTERACTION[c_r, c_h])
        reward = float(JOINT_REWARD[c_r * N_COMBOS + c_h, a_r * N_ACTIONS + a_h])
        stochastic = self.mode == "batch" or a_r in (DETECT, INSPECT) or a_h in (DETECT, INSPECT)
        u = counter_uniforms(self._stream, np.array([self._t]), _ALL_DRAWS)[0] if stochastic else _NO_DRAWS
        if self.mode == "reference":
            self._combos = [self._reference_next(c, a, u[2 * k]) for k, (c, a) in enumerate(((c_r, a_r), (c_h, a_h)))]
        else:
            self._combos = [self._batch_next(k, c, a, u[2 * k : 2 * k + 2]) for k, (c, a) in enumerate(((c_r, a_r), (c_h, a_h)))]
        self._last_reward = reward
        terminated = self.terminate_on_negative_reward and reward < 0
        if self.mode == "batch" and sum(self._counts.values()) >= self.n_onions:
            terminated = True
        truncated = not terminated and self._t >= self.max_steps
        adverse = was_interaction and a_r != NOOP and a_h != NOOP
        obs = {a: self._local_obs(k) for k, a in enumerate(AGENTS)}
        infos = self._infos(adverse=adverse)
        if terminated or truncated:
            self.agents = []
        return (
            obs,
            {a: reward for a in AGENTS},
            {a: terminated for a in AGENTS},
            {a: truncated for a in AGENTS},
            infos,
        )

    def _end_in_sink(self) -> tuple[dict, dict, dict, dict, dict]:
        self._sink = True
        self._last_reward = 0.0
        self.agents = []
        infos = self._infos(invalid=True)
        obs = {a: SINK_LOCAL_OBS.copy() for a in AGENTS}
        return obs, {a: 0.0 for a in AGENTS}, {a: True for a in AGENTS}, {a: False for a in AGENTS}, infos

    @staticmethod
    def _reference_next(combo: int, action: int, u: float) -> int:
        return int(LOCAL_FIRST[combo, action] if u < LOCAL_P_FIRST[combo, action] else LOCAL_SECOND[combo, action])

    def _batch_next(self, k: int, combo: int, action: int, u: np.ndarray) -> int:
        o, e, p = (int(v) for v in COMBOS[combo])
        if action == DETECT:
            if self._onions_left == 0:
                return combo
            self._onions_left -= 1
            self._blemished[k] = bool(u[0] < P_BLEMISHED)
            p_bad = P_REPORT_BAD_GIVEN_BLEMISHED if self._blemished[k] else P_REPORT_BAD_GIVEN_GOOD
            return int(COMBO_INDEX[O_CONVEYOR, E_HOME, BAD if u[1] < p_bad else GOOD])
        if action == INSPECT:
            truth = BAD if self._blemished[k] else GOOD
            seen = truth if u[0] < self.inspection_accuracy else BAD + GOOD - truth
            return int(COMBO_INDEX[O_FRONT, E_FRONT, seen])
        if action in (PLACE_CONVEYOR, PLACE_BIN):
            in_bin = action == PLACE_BIN
            key = ("tp" if in_bin else "fn") if self._blemished[k] else ("fp" if in_bin else "tn")
            self._counts[key] += 1
            self._blemished[k] = False
        return self._reference_next(combo, action, 0.0)

    # ------------------------------------------------------------------ rendering
    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called on OnionSortingEnv with render_mode=None")
            return None
        if self.render_mode == "ansi":
            return self._render_ansi()
        return render_rgb(self.joint_state_index)

    def _render_ansi(self) -> str:
        s = self.joint_state_index
        if s == SINK:
            return f"t={self._t} SINK (invalid action {self._action_names()})"
        parts = []
        for agent, (o, e, p, _) in zip(AGENTS, decode_joint(s)):
            parts.append(f"{agent}: onion={ONION_LOCATIONS[o]} eef={EEF_LOCATIONS[e]} pred={PREDICTIONS[p]}")
        text = f"t={self._t} " + " | ".join(parts) + f" | interaction={int(self.interaction)} last={self._action_names()} r={self._last_reward:+g}"
        if self.mode == "batch":
            text += " | " + " ".join(f"{k}={v}" for k, v in self._counts.items()) + f" left={self._onions_left}"
        return text

    def _action_names(self) -> str:
        if self._last_actions is None:
            return "-"
        return "(" + ", ".join(ACTIONS[a] for a in self._last_actions) + ")"

    def close(self) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------------------- factories and noise
def make_joint_onion_sorting_env(**kwargs: Any) -> JointEnv:
    """The joint (single-agent view) env of :class:`OnionSortingEnv`; ``kwargs`` go to its constructor."""
    return JointEnv(OnionSortingEnv(**kwargs))


def perceive_global_state(
    obs: np.ndarray,
    observer: str = "robot",
    eps: float = 0.3,
    rng: np.random.Generator | int | None = None,
    also_onion_location: bool = False,
) -> np.ndarray:
    """The global state as ``observer`` perceives it: the other agent's prediction mislabelled w.p. ``eps``.

    A known prediction (bad/good) flips to the other value; an unknown one stays (no onion seen). With
    ``also_onion_location`` the other agent's onion location is, independently with probability ``eps``,
    replaced by one of the other three locations (the result may be an invalid combination). The
    observer's own slice and both interaction flags are untouched.

    :param obs: global observations ``[..., 26]``
    :param observer: ``"robot"`` or ``"human"``
    :param eps: mislabelling probability
    :param rng: random generator, seed or ``None``
    :param also_onion_location: also corrupt the other agent's onion location
    :return: a noisy float32 copy
    """
    if observer not in AGENTS:
        raise ValueError(f"observer must be one of {list(AGENTS)}, got {observer!r}")
    obs = np.asarray(obs, dtype=np.float32)
    if obs.shape[-1:] != (GLOBAL_OBS_DIM,):
        raise ValueError(f"obs must have last dimension {GLOBAL_OBS_DIM}, got shape {obs.shape}")
    rng = as_generator(rng)
    offset = LOCAL_OBS_DIM * (1 - AGENTS.index(observer))
    noisy = mislabel_one_hot(obs, offset + 8, 3, eps, rng, among=(BAD, GOOD))
    if also_onion_location:
        noisy = mislabel_one_hot(noisy, offset, 4, eps, rng)
    return noisy

