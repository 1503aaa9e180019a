"""A PettingZoo parallel env (a Dec-MDP) seen by Stable-Baselines3 as one gymnasium env.

The joint env's observation is the global state (the agents' flattened local observations
concatenated), its action is the joint action, its reward the common team reward. Per-agent infos
stay available under ``info["agents"]`` and, where the env defines invalid-action masks, the joint
mask is offered through ``action_masks()`` as sb3-contrib expects.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_decairl.common.env_checks import REAL_KINDS, FaultyEnvError, flag_error, is_flag, kind_name, mask_error, shown

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.env_rules import ActionMaskRule, ObsRule, ViewRule, check_env_rules, check_rule, rule_attribute

RewardReduction = str | Callable[[dict[str, float]], float] | None
_REDUCTIONS: dict[str, Callable[[list[float]], float]] = {
    "mean": lambda r: float(np.mean(r)),
    "sum": lambda r: float(np.sum(r)),
    "first": lambda r: float(r[0]),
}


def layout_of_parallel_env(env: ParallelEnv) -> AgentLayout:
    """The :class:`AgentLayout` of a PettingZoo parallel env (local spaces flattened)."""
    agents = list(env.possible_agents)
    obs_spaces = [spaces.flatten_space(env.observation_space(a)) for a in agents]
    return AgentLayout(agents, obs_spaces, [env.action_space(a) for a in agents])


class JointEnv(gym.Env):
    """Expose a PettingZoo ``ParallelEnv`` whose agents share one reward as a single gymnasium env.

    :param parallel_env: the Dec-MDP; all agents ``Discrete`` or all ``Box``
    :param reward_reduction: how to combine the agents' rewards when they differ: ``"mean"``,
        ``"sum"``, ``"first"`` or a callable on the reward dict. ``None`` (default) requires a common
        reward, as a Dec-MDP has, and raises when the agents' rewards differ.

    The parallel env's optional rules (:mod:`sb3_decairl.common.env_rules`: ``action_mask_rule``, ``true_state_rule``,
    ``perception_rule``, ``agent_view_rules``) are checked against their Protocols here (a rule of the wrong shape is
    a ``TypeError``) and offered by the joint env under the same names.
    """

    def __init__(self, parallel_env: ParallelEnv, reward_reduction: RewardReduction = None) -> None:
        super().__init__()
        if not isinstance(parallel_env, ParallelEnv):
            raise TypeError(f"JointEnv needs a PettingZoo ParallelEnv, got {type(parallel_env).__name__}")
        if isinstance(reward_reduction, str) and reward_reduction not in _REDUCTIONS:
            raise ValueError(f"reward_reduction must be one of {sorted(_REDUCTIONS)} or a callable, got {reward_reduction!r}")
        check_env_rules(parallel_env)
        self.parallel_env = parallel_env
        self.reward_reduction = reward_reduction
        self.agent_layout = layout_of_parallel_env(parallel_env)
        self.observation_space = self.agent_layout.observation_space
        self.action_space = self.agent_layout.action_space
        self.metadata = dict(getattr(parallel_env, "metadata", {}))
        self.render_mode = getattr(parallel_env, "render_mode", None)
        self._last_obs: dict[str, np.ndarray] = {}
        self._last_infos: dict[str, dict[str, Any]] = {}
        #: the shape of each Box agent's observation, checked at every step (:meth:`_check_parts`)
        self._box_shapes = {a: space.shape for a in self.agents
                            if isinstance(space := parallel_env.observation_space(a), spaces.Box)}

    @property
    def agents(self) -> list[str]:
        """Agent names in layout order."""
        return self.agent_layout.agents

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        result = self.parallel_env.reset(seed=seed, options=options)
        if not (isinstance(result, tuple) and len(result) == 2 and all(isinstance(x, dict) for x in result)):
            raise FaultyEnvError(f"reset must return (observations, infos), two dicts by agent (PettingZoo's parallel "
                                 f"API), got {shown(result)}")
        obs, infos = result
        self._check_parts(obs)
        missing = [a for a in self.agents if a not in obs]
        if missing:
            raise FaultyEnvError(f"the observations of reset lack agent(s) {missing} (they hold {sorted(map(str, obs))})")
        self._last_obs = {a: obs[a] for a in self.agents}
        self._last_infos = {a: dict(infos.get(a, {})) for a in self.agents}
        return self._global_obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action)
        if action.shape != (self.agent_layout.joint_action_dim,):
            raise ValueError(
                f"joint action must have shape ({self.agent_layout.joint_action_dim},) for agents {self.agents}, "
                f"got {action.shape}"
            )
        live = list(self.parallel_env.agents)
        parts = self.agent_layout.split_actions(action)
        actions = {
            a: (int(part) if self.agent_layout.is_discrete else part.astype(np.float32))
            for a, part in zip(self.agents, parts)
            if a in live
        }
        result = self.parallel_env.step(actions)
        if not (isinstance(result, tuple) and len(result) == 5 and all(isinstance(x, dict) for x in result)):
            raise FaultyEnvError("step must return (observations, rewards, terminations, truncations, infos), five "
                                 f"dicts by agent (PettingZoo's parallel API), got {shown(result)}")
        obs, rewards, terminations, truncations, infos = result
        self._check_parts(obs, terminations, truncations)
        for a in self.agents:
            if a in obs:
                self._last_obs[a] = obs[a]
            if a in infos:
                self._last_infos[a] = dict(infos[a])
        reward = self._team_reward(rewards)
        ended = {a: bool(terminations.get(a, False)) or bool(truncations.get(a, False)) for a in self.agents}
        episode_over = not self.parallel_env.agents or all(ended.values())
        terminated = episode_over and any(bool(terminations.get(a, False)) for a in self.agents)
        truncated = episode_over and not terminated
        return self._global_obs(), reward, terminated, truncated, self._info()

    def action_masks(self) -> np.ndarray:
        """The joint invalid-action mask (sb3-contrib format): the agents' masks concatenated.

        Taken from the env's ``action_mask(agent)`` method when it has one, else from
        ``info[agent]["action_mask"]`` of the last step. Box agents have no masks.
        """
        if not self.agent_layout.is_discrete:
            raise AttributeError("action masks exist only for Discrete agents")
        masks = []
        mask_fn = getattr(self.parallel_env, "action_mask", None)
        for agent, n in zip(self.agents, self.agent_layout.action_dims):
            if callable(mask_fn):
                mask = mask_fn(agent)
            elif "action_mask" in self._last_infos.get(agent, {}):
                mask = self._last_infos[agent]["action_mask"]
            else:
                mask = np.ones(n, dtype=bool)
            error = mask_error(mask, n, f"the action mask of agent {agent!r}")
            if error is not None:
                raise FaultyEnvError(error)
            masks.append(np.asarray(mask, dtype=bool).reshape(n))
        return np.concatenate(masks)

    @property
    def true_state_rule(self) -> ObsRule | None:
        """The parallel env's :class:`~sb3_decairl.common.env_rules.TrueStateRule` (``global obs [B, obs_dim] -> true
        global state [B, obs_dim]``), or ``None``: where an agent perceives the others imperfectly (the feeding
        robot's perception model), the true state the discriminator judges, recovered from the observation."""
        return getattr(self.parallel_env, "true_state_rule", None)

    @property
    def perception_rule(self) -> Callable[[np.ndarray, np.random.Generator], np.ndarray] | None:
        """The parallel env's :class:`~sb3_decairl.common.env_rules.PerceptionRule` on a batch of true global states
        (``(states [B, obs_dim], rng) -> obs``), or ``None``: what the agents would perceive of those states (for the
        BC warm start's inputs)."""
        return getattr(self.parallel_env, "perception_rule", None)

    @property
    def agent_view_rules(self) -> dict[str, ViewRule]:
        """The parallel env's :class:`~sb3_decairl.common.env_rules.AgentViewRules`, ``agent -> (global obs -> the
        global state as that agent perceives it)``, for actors that read the global state at deployment (empty where
        every agent sees the others as they are)."""
        return dict(getattr(self.parallel_env, "agent_view_rules", None) or {})

    @property
    def action_mask_rule(self) -> ObsRule | None:
        """The parallel env's :class:`~sb3_decairl.common.env_rules.ActionMaskRule` (``global obs [B, obs_dim] ->
        joint masks [B, sum_i n_i]``), or ``None``.

        It lets the discriminator compute the masks of demonstrations recorded without them.
        """
        return getattr(self.parallel_env, "action_mask_rule", None)

    def render(self) -> Any:
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()

    # ------------------------------------------------------------------ helpers
    def _check_parts(self, obs: dict[str, Any], terminations: dict[str, Any] | None = None,
                     truncations: dict[str, Any] | None = None) -> None:
        """Raise :class:`FaultyEnvError` for an agent's observation of the wrong shape or kind (complex, object,
        string: ``spaces.flatten`` would cast, fail without a name or, for a scalar, make a short joint observation)
        or an agent's termination or truncation flag that is not a bool (``NaN``, a string: ``bool()`` of either is
        ``True``). The env copy and step are added by :class:`~sb3_decairl.common.env_checks.EnvCopyChecks`."""
        unknown = [a for a in (*obs, *(terminations or {}), *(truncations or {})) if a not in self.agent_layout.agents]
        if unknown:
            raise FaultyEnvError(f"the env returned agent(s) {sorted(set(map(str, unknown)))} that are not its "
                                 f"agents {self.agents}")
        for agent, part in obs.items():
            shape = self._box_shapes.get(agent)
            if shape is None:
                continue
            arr = part if isinstance(part, np.ndarray) else np.asarray(part)
            if arr.dtype.kind not in REAL_KINDS:
                raise FaultyEnvError(f"the observation of agent {agent!r} holds {kind_name(arr.dtype)}, not real "
                                     f"numbers: {shown(part)}")
            if arr.shape != shape:
                raise FaultyEnvError(f"the observation of agent {agent!r} has shape {arr.shape}, its observation "
                                     f"space's is {shape}: {shown(arr)}")
        for field, flags in (("termination", terminations), ("truncation", truncations)):
            for agent, flag in (flags or {}).items():
                if type(flag) is not bool and not is_flag(flag):
                    raise FaultyEnvError(flag_error(flag, f"the {field} flag of agent {agent!r}"))

    def _info(self) -> dict[str, Any]:
        """A fresh info dict per step (callers may keep or mutate it)."""
        return {"agents": {a: dict(info) for a, info in self._last_infos.items()}}

    def _global_obs(self) -> np.ndarray:
        parts = [
            spaces.flatten(self.parallel_env.observation_space(a), self._last_obs[a]).astype(np.float32)
            for a in self.agents
        ]
        return np.concatenate(parts)

    def _team_reward(self, rewards: dict[str, float]) -> float:
        for agent in self.agents:
            value = rewards.get(agent, 0.0)
            if isinstance(value, (str, bytes, bool)) or not isinstance(value, (numbers.Real, np.ndarray)) \
                    or not np.all(np.isfinite(value)):
                raise FaultyEnvError(f"the parallel env's reward of agent {agent!r} is {value!r} "
                                     f"({type(value).__name__}); a reward must be a finite number")
        values = [float(rewards[a]) for a in self.agents if a in rewards]
        if not values:
            return 0.0
        if self.reward_reduction is None:
            # np.allclose's test (rtol 1e-5, atol 1e-8) in plain Python: it runs every env step
            if not all(abs(v - values[0]) <= 1e-8 + 1e-5 * abs(values[0]) for v in values):
                raise ValueError(
                    f"the agents' rewards differ ({dict(zip(self.agents, values))}) but a Dec-MDP has one common "
                    "reward; pass reward_reduction='mean', 'sum', 'first' or a callable to combine them"
                )
            return values[0]
        if callable(self.reward_reduction):
            return float(self.reward_reduction(dict(rewards)))
        return _REDUCTIONS[self.reward_reduction](values)


#: ids whose joint env has a batched ``VecEnv`` (``factory(n_envs, seed=seed, **env_kwargs)``), see
#: :func:`register_batched_vec_env`
_BATCHED_VEC_ENVS: dict[str, Callable[..., VecEnv]] = {}


def register_batched_vec_env(env_id: str, factory: Callable[..., VecEnv]) -> None:
    """Declare that ``env_id`` has a batched ``VecEnv``: :func:`make_joint_vec_env` then builds it instead of a
    ``DummyVecEnv`` of ``gymnasium.make`` copies (same transitions, much faster).

    :param env_id: the registered gymnasium id of the joint env
    :param factory: ``factory(n_envs, seed=seed, **env_kwargs) -> VecEnv``; it may raise ``ValueError`` for env
        arguments it does not support, and the ``DummyVecEnv`` is built then
    """
    _BATCHED_VEC_ENVS[env_id] = factory


def agent_layout_of(obj: Any) -> AgentLayout:
    """The :class:`AgentLayout` of an env, a ``VecEnv``, or anything that carries one (a policy, a model).

    Looked up, in order: ``obj.agent_layout`` (or ``obj.agent_layout``); for a ``VecEnv`` its first env's ``agent_layout`` (through
    wrappers); for a gymnasium env its wrapped ``agent_layout``; for a PettingZoo ``ParallelEnv`` the layout of
    its spaces; for a model, its ``policy.agent_layout``. This is the only place that knows where layouts live.

    :raises ValueError: when ``obj`` has no layout (wrap a PettingZoo ParallelEnv in :class:`JointEnv`)
    """
    # lazily: an object of this package that still answers to ``layout`` (the earlier name) warns when it is read
    candidates = (lambda: getattr(obj, "agent_layout", None), lambda: getattr(obj, "layout", None),
                  lambda: getattr(getattr(obj, "policy", None), "agent_layout", None))
    for candidate in candidates:
        found = candidate()
        if isinstance(found, AgentLayout):
            return found
    found = None
    if isinstance(obj, ParallelEnv):
        return layout_of_parallel_env(obj)
    if isinstance(obj, VecEnv):
        try:
            found = obj.get_attr("agent_layout", indices=[0])[0]
        except (AttributeError, IndexError):
            found = None
    elif isinstance(obj, gym.Env):
        try:
            found = obj.get_wrapper_attr("agent_layout")
        except AttributeError:
            found = None
    if not isinstance(found, AgentLayout):
        raise ValueError(
            f"{type(obj).__name__} has no agent_layout: wrap a PettingZoo ParallelEnv in "
            "sb3_decairl.common.joint_env.JointEnv, or pass the layout explicitly"
        )
    return found


def as_vec_env(env: Any, n_envs: int = 1, seed: int | None = None, env_kwargs: dict[str, Any] | None = None,
               vec_env: str | None = None, n_workers: int | None = None) -> VecEnv:
    """An SB3 ``VecEnv`` of joint envs from what a user hands over.

    :param env: a ``VecEnv`` (returned as is), a registered gymnasium id (:func:`make_joint_vec_env` with
        ``n_envs`` copies: the batched VecEnv where the id has one), a joint gymnasium env (wrapped in a one-env
        ``DummyVecEnv``; the env itself is not copied) or a PettingZoo ``ParallelEnv`` (wrapped in
        :class:`JointEnv` first)
    :param n_envs: copies when ``env`` is an id
    :param seed: seed of the copies when ``env`` is an id
    :param env_kwargs: the env's constructor arguments when ``env`` is an id (refused otherwise)
    :param vec_env: where the copies run when ``env`` is an id: ``None`` (the id's batched VecEnv, else in this
        process), ``"dummy"`` or ``"subproc"`` (worker processes, see :func:`make_joint_vec_env`); ignored otherwise
        (as ``n_envs``)
    :param n_workers: worker processes with ``vec_env="subproc"``
    """
    if env_kwargs and not isinstance(env, str):
        raise TypeError("env_kwargs apply when env is an id; pass a built env without them")
    if vec_env is not None and vec_env not in VEC_ENV_NAMES:
        raise ValueError(f"vec_env must be one of {VEC_ENV_NAMES} or None, got {vec_env!r}")
    if n_workers is not None and vec_env != "subproc":
        raise ValueError(f'n_workers applies to vec_env="subproc" (worker processes), got vec_env={vec_env!r}')
    if isinstance(env, VecEnv):
        return env
    if isinstance(env, str):
        return make_joint_vec_env(env, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=vec_env,
                                  n_workers=n_workers)
    if isinstance(env, ParallelEnv):
        env = JointEnv(env)
    if isinstance(env, gym.Env):
        single = env
        return DummyVecEnv([lambda: single])
    raise TypeError(
        f"env must be a gymnasium env id, a gymnasium Env, a PettingZoo ParallelEnv or an SB3 VecEnv, got {type(env).__name__}"
    )


def env_rule(env: Any, rule: type | str) -> Any:
    """An optional rule an env offers (:mod:`sb3_decairl.common.env_rules`), checked against its Protocol, or ``None``.

    Looked up on ``env`` itself, else on the first env of a ``VecEnv``, else through a gymnasium env's wrappers.

    :param env: a joint gymnasium env (through wrappers) or a ``VecEnv`` of them
    :param rule: the rule's Protocol (:class:`~sb3_decairl.common.env_rules.ActionMaskRule`,
        :class:`~sb3_decairl.common.env_rules.TrueStateRule`, :class:`~sb3_decairl.common.env_rules.PerceptionRule`,
        :class:`~sb3_decairl.common.env_rules.AgentViewRules`) or its attribute name
    :return: the callable (for ``AgentViewRules`` the dict agent -> view rule), ``None`` where the env offers none
    :raises TypeError: when the env's attribute does not have the Protocol's shape
    """
    name = rule_attribute(rule)
    owner = type(env).__name__
    found = getattr(env, name, None)
    if found is None and isinstance(env, VecEnv):
        try:
            found = env.get_attr(name, indices=[0])[0]
        except AttributeError:
            found = None
        copies = getattr(getattr(env, "unwrapped", env), "envs", None)  # a DummyVecEnv's (behind VecEnv wrappers)
        inner = f"{type(copies[0].unwrapped).__name__} in " if copies and hasattr(copies[0], "unwrapped") else "the envs of "
        owner = f"{inner}{owner}"
    elif found is None and isinstance(env, gym.Env):
        try:
            found = env.get_wrapper_attr(name)
        except AttributeError:
            found = None
        owner = type(env.unwrapped).__name__
    return check_rule(found, name, owner)


def action_mask_rule(env: Any) -> ObsRule | None:
    """An env's :class:`~sb3_decairl.common.env_rules.ActionMaskRule`, global observations to joint action masks, if
    any.

    :param env: a joint gymnasium env (through wrappers) or a ``VecEnv`` of them
    """
    return env_rule(env, ActionMaskRule)


def vec_env_mask_getter(
    env: VecEnv, agent_layout: AgentLayout, as_bool: bool = True
) -> Callable[[], np.ndarray] | None:
    """How to read the joint action masks of all envs of ``env`` (``[n_envs, sum_i n_i]`` bool), or ``None``.

    A VecEnv's own ``action_masks()`` method first (a batched env), else the envs' ``action_masks`` as
    sb3-contrib's ``get_action_masks`` reads them. Box agents have no masks.

    :param as_bool: convert to bool; ``False`` gives the env's own values (a check can then see a ``NaN``, which bool
        makes ``True``)
    """
    if not agent_layout.is_discrete:
        return None
    convert = (lambda masks: np.asarray(masks, dtype=bool)) if as_bool else np.asarray
    direct = getattr(env, "action_masks", None)
    if callable(direct):
        return lambda: convert(direct())
    if is_masking_supported(env):
        return lambda: convert(get_action_masks(env))
    return None


def make_joint_vec_env(
    env_id_or_factory: str | Callable[..., ParallelEnv | gym.Env],
    n_envs: int = 1,
    seed: int | None = None,
    vec_env_cls: type[VecEnv] | str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    vec_env_kwargs: dict[str, Any] | None = None,
    monitor_dir: str | None = None,
    reward_reduction: RewardReduction = None,
    n_workers: int | None = None,
) -> VecEnv:
    """Build a monitored SB3 ``VecEnv`` of joint envs, as ``stable_baselines3.common.env_util.make_vec_env`` does.

    :param env_id_or_factory: a registered gymnasium id of a joint env, or a callable returning either a
        PettingZoo ``ParallelEnv`` (wrapped in :class:`JointEnv`) or a gymnasium env. An id with a batched
        ``VecEnv`` (:func:`register_batched_vec_env`) gets that one when no VecEnv class, VecEnv arguments or
        monitor folder are asked for.
    :param n_envs: number of copies
    :param seed: seed of the first copy (copy ``i`` gets ``seed + i``)
    :param vec_env_cls: where the copies run: ``None`` (default: the id's batched VecEnv where it has one, else a
        ``DummyVecEnv``), ``"dummy"`` (a ``DummyVecEnv``: every copy in this process), ``"subproc"`` (a
        :class:`~sb3_decairl.common.worker_vec_env.WorkerVecEnv`: the copies spread over ``n_workers`` worker
        processes, each stepping its block of copies in turn; same transitions as ``"dummy"`` for the same seed, whatever
        the number of workers) or a VecEnv class (``DummyVecEnv``, SB3's ``SubprocVecEnv``: one process per copy).
        No id gets worker processes by default (they cost a start of a few seconds, and code such as the feeding
        scripted expert reads the copies in this process, ``venv.envs``); the feeding recipe asks for them
        (``sb3_decairl.envs.feeding.training.FEEDING_DEC_AIRL_CONFIG``)
    :param env_kwargs: keyword arguments for the env constructor
    :param vec_env_kwargs: keyword arguments for the VecEnv constructor (for ``"subproc"``: ``start_method``)
    :param monitor_dir: where ``Monitor`` writes its CSV files (none when ``None``)
    :param reward_reduction: passed to :class:`JointEnv` for factories returning parallel envs
    :param n_workers: worker processes of ``vec_env_cls="subproc"`` (default: the machine's cores, at most
        ``n_envs``); refused with another ``vec_env_cls``
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}")
    env_kwargs = dict(env_kwargs or {})
    vec_env_cls, vec_env_kwargs = resolve_vec_env_cls(vec_env_cls, n_workers, vec_env_kwargs)

    batched = _BATCHED_VEC_ENVS.get(env_id_or_factory) if isinstance(env_id_or_factory, str) else None
    if batched is not None and vec_env_cls is None and not vec_env_kwargs and monitor_dir is None:
        try:
            return batched(n_envs, seed=seed, **env_kwargs)
        except ValueError:
            pass  # env arguments the batched env does not support: build the DummyVecEnv below
    if isinstance(env_id_or_factory, str):
        factory: Callable[..., gym.Env] = _RegisteredEnvFactory(env_id_or_factory)
    else:
        factory = _JointFactory(env_id_or_factory, reward_reduction)
    return make_vec_env(
        factory,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        vec_env_cls=vec_env_cls,
        vec_env_kwargs=vec_env_kwargs,
        monitor_dir=monitor_dir,
    )


#: the names :func:`make_joint_vec_env` takes for where the copies run
VEC_ENV_NAMES = ("dummy", "subproc")


def resolve_vec_env_cls(vec_env_cls: type[VecEnv] | str | None, n_workers: int | None = None,
                        vec_env_kwargs: dict[str, Any] | None = None) -> tuple[type[VecEnv] | None, dict[str, Any] | None]:
    """The VecEnv class and its arguments of :func:`make_joint_vec_env`'s ``vec_env_cls`` and ``n_workers``.

    :raises ValueError: for an unknown name, or ``n_workers`` without ``"subproc"``
    """
    if isinstance(vec_env_cls, str):
        if vec_env_cls not in VEC_ENV_NAMES:
            raise ValueError(f"vec_env_cls must be one of {VEC_ENV_NAMES}, a VecEnv class or None, got {vec_env_cls!r}")
        if vec_env_cls == "dummy":
            vec_env_cls = DummyVecEnv
        else:
            from sb3_decairl.common.worker_vec_env import WorkerVecEnv

            vec_env_cls = WorkerVecEnv
            vec_env_kwargs = {**(vec_env_kwargs or {}), **({} if n_workers is None else {"n_workers": n_workers})}
            return vec_env_cls, vec_env_kwargs
    if n_workers is not None:
        raise ValueError('n_workers applies to vec_env_cls="subproc" (worker processes), got '
                         f"vec_env_cls={getattr(vec_env_cls, '__name__', vec_env_cls)!r}")
    return vec_env_cls, vec_env_kwargs


class _RegisteredEnvFactory:
    """Picklable ``gymnasium.make`` of an id; imports ``sb3_decairl`` first, so that ``SubprocVecEnv``
    workers started with ``forkserver`` or ``spawn`` know the package's registered ids."""

    def __init__(self, env_id: str) -> None:
        self.env_id = env_id

    def __call__(self, **kwargs: Any) -> gym.Env:
        import sb3_decairl  # noqa: F401  (registers the joint envs in this process)

        return gym.make(self.env_id, **kwargs)


class _JointFactory:
    """Picklable env factory (``SubprocVecEnv`` sends it to the workers)."""

    def __init__(self, factory: Callable[..., ParallelEnv | gym.Env], reward_reduction: RewardReduction) -> None:
        self.factory = factory
        self.reward_reduction = reward_reduction

    def __call__(self, **kwargs: Any) -> gym.Env:
        env = self.factory(**kwargs)
        if isinstance(env, ParallelEnv):
            return JointEnv(env, reward_reduction=self.reward_reduction)
        if isinstance(env, gym.Env):
            return env
        raise TypeError(f"the env factory must return a PettingZoo ParallelEnv or a gymnasium Env, got {type(env).__name__}")
