"""imitation's types in and out: demonstrations, rollouts, policies and the learned reward as a ``RewardNet``.

imitation (``pip install "sb3-decairl[imitation]"``) is optional: the conversions into :class:`JointDemos`
work on anything shaped like imitation's types (duck typed); the ones that build imitation objects need it.

Rules of the conversions (imitation has no truncation flag of its own):

- **Trajectories** (``Trajectory`` / ``TrajectoryWithRew``, or anything with ``obs``, ``acts``, ``terminal``):
  one episode each; the last step is truncated (a time limit, no terminal state) when ``terminal`` is ``False``
  or the last step's info has ``"TimeLimit.truncated": True`` (imitation's ``rollout`` marks every finished
  episode ``terminal`` and keeps the infos only with ``exclude_infos=False``).
- **Transitions** (``Transitions`` / ``TransitionsWithRew``: ``obs``, ``acts``, ``next_obs``, ``dones``, ``infos``),
  rows in time order: an episode ends at row ``i`` when ``dones[i]`` is set, when ``next_obs[i]`` differs from
  ``obs[i + 1]`` (the next row starts another episode) or at the last row. An episode end is truncated when
  ``infos[i]["TimeLimit.truncated"]`` is ``True`` or ``dones[i]`` is ``False`` (the data stopped before a
  terminal state: ``flatten_trajectories`` of a non-terminal trajectory). :func:`to_imitation_transitions`
  writes ``dones`` at every episode end and the flag in the infos, so a round trip is exact. (Two episodes with
  no ``done`` between them, the second starting exactly where the first stopped, read as one; shuffled rows read
  as one-row episodes, which changes nothing the discriminator uses.)
- **Action masks** travel in the step infos as ``"action_mask"`` (joint, ``[sum_i n_i]`` bool), both ways; without
  them DecAIRL takes the env's ``action_mask_rule`` for the expert's ``log pi``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.predict_signature import accepts_action_masks
from sb3_decairl.common.validation import field_array

#: the info key that marks an episode end as a time limit (imitation has no truncation flag)
TIME_LIMIT_KEY = "TimeLimit.truncated"
#: the info key under which action masks travel in imitation's trajectories and transitions
MASK_KEY = "action_mask"


def require_imitation() -> Any:
    """Import and return the ``imitation`` package, with an install hint when it is missing."""
    try:
        import imitation
    except ImportError as exc:  # pragma: no cover - depends on the lane
        raise ImportError(
            "this needs imitation (pip install 'sb3-decairl[imitation]'; it brings imitation 1.0.1 with "
            "stable-baselines3 2.2.1 and gymnasium 0.29)"
        ) from exc
    return imitation


# ---------------------------------------------------------------------- into JointDemos
def is_transitions_like(data: Any) -> bool:
    """Whether ``data`` looks like imitation's ``Transitions`` (flat arrays ``obs``, ``acts``, ``next_obs``, ``dones``).

    :param data: any object
    """
    return all(hasattr(data, name) for name in ("obs", "acts", "next_obs", "dones")) and not hasattr(data, "terminal")


def is_trajectory_like(item: Any) -> bool:
    """Whether ``item`` looks like one imitation ``Trajectory`` (``obs``, ``acts`` and ``terminal``).

    :param item: any object
    """
    return all(hasattr(item, name) for name in ("obs", "acts", "terminal"))


def _info_list(infos: Any, n: int, name: str) -> list[Mapping[str, Any]] | None:
    if infos is None:
        return None
    if len(infos) != n:
        raise ValueError(f"{name} has {len(infos)} entries, expected one per row ({n})")
    out = [info if isinstance(info, Mapping) else {} for info in infos]
    return out


def _masks_from_infos(infos: list[Mapping[str, Any]] | None, name: str) -> np.ndarray | None:
    if infos is None or not infos or not all(MASK_KEY in info for info in infos):
        return None
    try:
        return np.stack([np.asarray(info[MASK_KEY], dtype=bool) for info in infos])
    except ValueError as exc:
        raise ValueError(f"the {MASK_KEY!r} entries of {name} have inconsistent shapes: {exc}") from exc


def joint_demos_from_transitions(transitions: Any, agent_layout: AgentLayout) -> JointDemos:
    """:class:`JointDemos` from imitation's ``Transitions`` / ``TransitionsWithRew`` (rules in the module doc).

    :param transitions: rows in time order with ``obs``, ``acts``, ``next_obs``, ``dones``, optional ``infos`` and
        ``rews``
    :param agent_layout: the agent layout of the joint env
    :raises ValueError: naming the field, for shapes that do not fit the layout or an empty batch
    """
    obs = field_array("transitions.obs", transitions.obs, "float")
    next_obs = field_array("transitions.next_obs", transitions.next_obs, "float")
    n = len(obs) if obs.ndim else 0
    if n == 0:
        raise ValueError("transitions.obs has 0 rows: the demonstrations are empty")
    if obs.ndim != 2 or obs.shape[1] != agent_layout.global_obs_dim:
        raise ValueError(f"transitions.obs must have shape [N, {agent_layout.global_obs_dim}], got {obs.shape}")
    if next_obs.shape != obs.shape:
        raise ValueError(f"transitions.next_obs must have the shape of obs {obs.shape}, got {next_obs.shape}")
    dones = field_array("transitions.dones", transitions.dones, "bool")
    if dones.shape != (n,):
        raise ValueError(f"transitions.dones must have shape [{n}], got {dones.shape}")
    acts = field_array("transitions.acts", transitions.acts, "int" if agent_layout.is_discrete else "float")
    if acts.ndim == 1:
        acts = acts.reshape(n, -1)
    infos = _info_list(getattr(transitions, "infos", None), n, "transitions.infos")
    ends = dones.copy()
    ends[-1] = True
    ends[:-1] |= ~np.all(next_obs[:-1] == obs[1:], axis=1)
    flagged = np.zeros(n, dtype=bool) if infos is None else np.array([bool(i.get(TIME_LIMIT_KEY, False)) for i in infos])
    truncated = ends & (flagged | ~dones)
    rews = getattr(transitions, "rews", None)
    return JointDemos(
        obs,
        acts,
        next_obs,
        ends,
        np.concatenate([[0], np.cumsum(ends[:-1])]).astype(np.int64),
        agent_layout,
        rewards=None if rews is None else np.asarray(rews),
        truncated=truncated,
        action_masks=_masks_from_infos(infos, "transitions.infos"),
    )


def joint_demos_from_imitation(demos: Any, agent_layout: AgentLayout) -> JointDemos:
    """:class:`JointDemos` from imitation's demonstration types.

    :param demos: ``Transitions`` / ``TransitionsWithRew``, a sequence of ``Trajectory`` / ``TrajectoryWithRew``
        (imitation's or any with ``obs``, ``acts``, ``terminal``), or an iterable (a generator) of them, read once
    :param agent_layout: the agent layout of the joint env
    :raises TypeError: for anything else
    :raises ValueError: naming the field, for malformed content
    """
    if is_transitions_like(demos):
        return joint_demos_from_transitions(demos, agent_layout)
    if isinstance(demos, (str, bytes, Mapping, np.ndarray)) or not isinstance(demos, Iterable):
        raise TypeError(
            "expected imitation Transitions or an iterable of imitation-style trajectories (obs, acts, terminal), "
            f"got {type(demos).__name__}"
        )
    items = list(demos)
    if not items:
        raise ValueError("the trajectories are empty: the demonstrations are empty")
    bad = [k for k, item in enumerate(items) if not is_trajectory_like(item)]
    if bad:
        raise TypeError(
            f"trajectories[{bad[0]}] is a {type(items[bad[0]]).__name__}, not a trajectory (with obs, acts, terminal)"
        )
    return JointDemos.from_trajectories(items, agent_layout)


# ---------------------------------------------------------------------- out of JointDemos
def _object_array(values: Sequence[Any]) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = list(values)
    return out


def to_imitation_transitions(demos: JointDemos) -> Any:
    """imitation's ``TransitionsWithRew`` (with rewards) or ``Transitions`` from :class:`JointDemos`.

    ``dones`` is set at every episode end (imitation's ``rollout`` convention: a time limit ends the episode as
    well); time-limit ends carry ``"TimeLimit.truncated": True`` in their info, recorded masks ``"action_mask"``.

    :param demos: the demonstrations (any rows, also a row subsample)
    """
    require_imitation()
    from imitation.data import types

    infos: list[dict[str, Any]] = [{} for _ in range(len(demos))]
    for row in np.flatnonzero(demos.truncated):
        infos[row][TIME_LIMIT_KEY] = True
    if demos.action_masks is not None:
        for row, mask in enumerate(demos.action_masks):
            infos[row][MASK_KEY] = mask
    fields = {
        "obs": demos.obs.copy(),
        "acts": demos.acts.copy(),
        "infos": _object_array(infos),
        "next_obs": demos.next_obs.copy(),
        "dones": demos.dones.copy(),
    }
    if demos.rewards is None:
        return types.Transitions(**fields)
    return types.TransitionsWithRew(**fields, rews=demos.rewards.copy())


# ---------------------------------------------------------------------- rollouts with imitation
def as_imitation_policy(
    policy: Any, venv: VecEnv | None = None, deterministic: bool = True
) -> Callable[[np.ndarray, Any, np.ndarray | None], tuple[np.ndarray, Any]]:
    """A callable for imitation's ``rollout.rollout`` / ``generate_trajectories`` from anything with SB3's ``predict``.

    imitation calls ``policy(obs, state, episode_start)`` for a callable and ``predict`` without masks for SB3
    objects; on a masked env (the onion line: an invalid action ends the episode) pass ``venv`` so that the
    current masks reach a ``predict`` that takes ``action_masks``.

    :param policy: an expert (``OnionSortingExpert``), a DecPPO / DecAIRL model, any object with ``predict``
    :param venv: the VecEnv the rollout steps (its ``action_masks()`` are read before each step)
    :param deterministic: passed to ``predict``
    """
    if not callable(getattr(policy, "predict", None)):
        raise TypeError(f"policy must have SB3's predict(obs, state, episode_start, deterministic), got {type(policy).__name__}")
    masks = getattr(venv, "action_masks", None) if venv is not None and accepts_action_masks(policy) else None

    def act(obs: np.ndarray, state: Any, episode_start: np.ndarray | None) -> tuple[np.ndarray, Any]:
        kwargs: dict[str, Any] = {"state": state, "episode_start": episode_start, "deterministic": deterministic}
        if callable(masks):
            kwargs["action_masks"] = np.asarray(masks(), dtype=bool)
        return policy.predict(obs, **kwargs)

    return act


class RolloutInfoVecWrapper(VecEnvWrapper):
    """imitation's ``RolloutInfoWrapper`` for a whole VecEnv (a batched one such as ``OnionSortingVecEnv`` has no
    per-env gymnasium envs to wrap).

    At each episode end, ``info["rollout"]`` holds ``{"obs": [T + 1, obs_dim], "rews": [T]}`` of that episode, the
    observations and rewards seen beneath this wrapper, which is what ``rollout.rollout(..., unwrap=True)`` (its
    default) reads. Put it directly around the env, beneath wrappers that change observations or rewards.

    :param venv: the VecEnv
    """

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self._obs: list[list[np.ndarray]] = [[] for _ in range(venv.num_envs)]
        self._rews: list[list[float]] = [[] for _ in range(venv.num_envs)]

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        self._obs = [[np.array(o, copy=True)] for o in obs]  # type: ignore[union-attr]
        self._rews = [[] for _ in range(self.num_envs)]
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rews, dones, infos = self.venv.step_wait()
        for i in range(self.num_envs):
            self._rews[i].append(float(rews[i]))
            if dones[i]:
                self._obs[i].append(np.array(infos[i].get("terminal_observation", obs[i]), copy=True))
                if "rollout" in infos[i]:
                    raise ValueError("info['rollout'] is already set: wrap the env in RolloutInfoVecWrapper only once")
                infos[i]["rollout"] = {"obs": np.stack(self._obs[i]), "rews": np.asarray(self._rews[i], dtype=np.float32)}
                self._obs[i] = [np.array(obs[i], copy=True)]
                self._rews[i] = []
            else:
                self._obs[i].append(np.array(obs[i], copy=True))
        return obs, rews, dones, infos


def rollout_joint_demos(
    policy: Any,
    venv: VecEnv,
    agent_layout: AgentLayout,
    min_episodes: int | None = None,
    min_timesteps: int | None = None,
    seed: int | None = None,
    deterministic: bool = True,
) -> JointDemos:
    """Record demonstrations with imitation's ``rollout.rollout`` (keeping the infos, so time limits and masks are
    known) and convert them: the imitation route to what :meth:`JointDemos.record` does natively.

    :param policy: anything with SB3's ``predict`` (see :func:`as_imitation_policy`)
    :param venv: the joint VecEnv (not wrapped in :class:`RolloutInfoVecWrapper`: its own obs are the raw ones)
    :param agent_layout: the agent layout
    :param min_episodes: imitation's ``make_sample_until(min_episodes=...)``
    :param min_timesteps: imitation's ``make_sample_until(min_timesteps=...)``
    :param seed: seeds imitation's shuffling of the episodes
    :param deterministic: passed to ``predict``
    """
    require_imitation()
    from imitation.data import rollout

    trajectories = rollout.rollout(
        as_imitation_policy(policy, venv, deterministic=deterministic),
        venv,
        rollout.make_sample_until(min_timesteps=min_timesteps, min_episodes=min_episodes),
        rng=np.random.default_rng(seed),
        unwrap=False,
        exclude_infos=False,
        verbose=False,
    )
    return joint_demos_from_imitation(trajectories, agent_layout)


# ---------------------------------------------------------------------- the learned reward as a RewardNet
def _reward_net_base() -> type:
    require_imitation()
    from imitation.rewards.reward_nets import RewardNet

    return RewardNet


def _one_hot_to_indices(action: th.Tensor, agent_layout: AgentLayout) -> th.Tensor:
    """Joint action indices ``[B, n_agents]`` from one-hot blocks ``[B, sum_i n_i]`` (imitation's preprocessing)."""
    blocks = th.split(action, list(agent_layout.action_dims), dim=-1)
    return th.stack([block.argmax(dim=-1) for block in blocks], dim=-1)


def make_imitation_reward_net(reward_net: Any, shaped: bool = False) -> Any:
    """The learned reward as an imitation ``RewardNet``, e.g. for ``RewardVecEnvWrapper`` or imitation's trainers.

    ``forward(state, action, next_state, done)`` returns ``g(s, a)`` (``shaped=False``: the learned common reward,
    ``DecAIRL.reward``) or ``f = g + gamma (1 - done) h(s') - h(s)`` (``shaped=True``). It wraps the net itself
    (no copy): its parameters are those of the trainer. Discrete joint actions are read as integer indices
    ``[B, n_agents]`` (its ``preprocess`` keeps them so) or as imitation's one-hot blocks ``[B, sum_i n_i]``.

    :param reward_net: a ``DecAIRL`` trainer (its ``reward_net``) or a :class:`ShapedRewardNet`
    :param shaped: expose ``f`` instead of ``g``
    """
    net = getattr(reward_net, "reward_net", reward_net)
    if not (hasattr(net, "base") and hasattr(net, "potential") and isinstance(getattr(net, "agent_layout", None), AgentLayout)):
        raise TypeError(f"reward_net must be a DecAIRL trainer or a ShapedRewardNet, got {type(reward_net).__name__}")
    return _imitation_reward_net_class()(net, shaped=shaped)


_CLASS_CACHE: dict[str, type] = {}


def _imitation_reward_net_class() -> type:
    """The ``DecAIRLRewardNet`` class (built on first use, since its base class is imitation's)."""
    if "cls" in _CLASS_CACHE:
        return _CLASS_CACHE["cls"]
    base_class = _reward_net_base()

    class DecAIRLRewardNet(base_class):  # type: ignore[valid-type, misc]
        """Dec-AIRL's reward net seen through imitation's ``RewardNet`` interface (see :func:`make_imitation_reward_net`).

        :param reward_net: the :class:`ShapedRewardNet`
        :param shaped: expose ``f`` (``True``) or ``g`` (``False``)
        """

        layout = renamed_attribute("layout", "agent_layout")

        def __init__(self, reward_net: Any, shaped: bool = False) -> None:
            agent_layout: AgentLayout = reward_net.agent_layout
            super().__init__(agent_layout.observation_space, agent_layout.action_space, normalize_images=False)
            self.net = reward_net
            self.agent_layout = agent_layout
            self.shaped = bool(shaped)

        def _actions(self, action: th.Tensor) -> th.Tensor:
            if not self.agent_layout.is_discrete:
                return action.float()
            width = int(sum(self.agent_layout.action_dims))
            if action.dim() == 2 and action.shape[1] == width and width != self.agent_layout.n_agents:
                return _one_hot_to_indices(action, self.agent_layout)
            return action.long().reshape(action.shape[0], self.agent_layout.n_agents)

        def forward(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor, done: th.Tensor) -> th.Tensor:
            """``g(s, a)`` (or ``f``) of shape ``[B]``; in training mode the net's input normalization is updated,
            as in the trainer's own discriminator steps (imitation's ``predict*`` run it in eval mode).

            :param state: raw global observations ``[B, obs_dim]``
            :param action: joint actions, integer indices ``[B, n_agents]`` or one-hot blocks ``[B, sum_i n_i]``
            :param next_state: next global observations (used by ``f`` only)
            :param done: ``1`` where the shaping term drops ``h(s')`` (a terminal state)
            """
            acts = self._actions(action)
            g = self.net.base(state.float(), acts)
            if not self.shaped:
                return g
            return g + self.net.shaping(state.float(), next_state.float(), done.float())

        def preprocess(
            self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray, done: np.ndarray
        ) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
            """Tensors on the net's device: raw float observations, joint actions as given (integer indices for
            Discrete agents, not one-hot), ``done`` as float."""
            device = self.device
            act_dtype = th.long if self.agent_layout.is_discrete else th.float32
            state_th = th.as_tensor(np.asarray(state), dtype=th.float32, device=device)
            next_th = th.as_tensor(np.asarray(next_state), dtype=th.float32, device=device)
            if state_th.shape != next_th.shape:
                raise ValueError(f"next_state must have the shape of state {tuple(state_th.shape)}, got {tuple(next_th.shape)}")
            action_th = th.as_tensor(np.asarray(action), dtype=act_dtype, device=device)
            done_th = th.as_tensor(np.asarray(done), dtype=th.float32, device=device)
            return state_th, action_th, next_th, done_th

    _CLASS_CACHE["cls"] = DecAIRLRewardNet
    return DecAIRLRewardNet


def reward_fn_of(reward_net: Any, shaped: bool = False, entropy_bonus: bool = False) -> Callable[..., np.ndarray]:
    """A ``reward_fn(obs, acts, next_obs, dones, ...) -> rewards`` of the learned reward, for DecPPO's ``reward_fn``
    hook or imitation's ``RewardVecEnvWrapper`` (it does not need imitation).

    AIRL's reward is a maximum-entropy reward: at the optimum ``f(s, a) = log pi_E(a | s)`` (up to shaping), which
    is never positive, so a learner that maximises it without an entropy term on an env whose episodes can end
    early learns to end them. ``entropy_bonus=True`` gives the learner the max-ent objective the reward was learned
    for, ``r = reward - sum_i log pi_i(a_i | s_i)`` with the learner's OWN log-probs of its actions (DecPPO passes
    them to the hook as ``agent_log_probs``); no env reward or expert information is involved.

    :param reward_net: a ``DecAIRL`` trainer or a :class:`ShapedRewardNet`
    :param shaped: ``f`` instead of ``g``; the shaping term uses the hook's ``terminated`` where it is given
        (DecPPO passes it), else ``dones``
    :param entropy_bonus: add the learner's ``-log pi`` (needs ``agent_log_probs``: DecPPO's hook, not imitation's
        ``RewardVecEnvWrapper``)
    """
    net = getattr(reward_net, "reward_net", reward_net)
    if not (hasattr(net, "base") and isinstance(getattr(net, "agent_layout", None), AgentLayout)):
        raise TypeError(f"reward_net must be a DecAIRL trainer or a ShapedRewardNet, got {type(reward_net).__name__}")
    agent_layout: AgentLayout = net.agent_layout

    def reward_fn(
        obs: np.ndarray,
        acts: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
        terminated: np.ndarray | None = None,
        agent_log_probs: np.ndarray | None = None,
    ) -> np.ndarray:
        device = next(net.parameters()).device
        act_dtype = th.long if agent_layout.is_discrete else th.float32
        obs_t = th.as_tensor(np.asarray(obs), dtype=th.float32, device=device)
        acts_t = th.as_tensor(np.asarray(acts), dtype=act_dtype, device=device).reshape(len(obs_t), -1)
        was_training = net.training
        net.eval()
        try:
            with th.no_grad():
                out = net.base(obs_t, acts_t)
                if shaped:
                    ends = dones if terminated is None else terminated
                    next_t = th.as_tensor(np.asarray(next_obs), dtype=th.float32, device=device)
                    out = out + net.shaping(obs_t, next_t, th.as_tensor(np.asarray(ends), dtype=th.float32, device=device))
        finally:
            net.train(was_training)
        rewards = out.cpu().numpy().astype(np.float32)
        if entropy_bonus:
            if agent_log_probs is None:
                raise ValueError(
                    "entropy_bonus needs agent_log_probs (the learner's log-probs of its actions): use it as DecPPO's "
                    "reward_fn, which passes them"
                )
            rewards = rewards - np.asarray(agent_log_probs, dtype=np.float32).reshape(len(rewards), -1).sum(axis=1)
        return rewards

    return reward_fn


# ---------------------------------------------------------------------- imitation's AIRL on a masked env
def masked_airl(mask_rule: Callable[[np.ndarray], np.ndarray], generator_reward: str = "f") -> type:
    """imitation's ``AIRL`` whose discriminator ``log pi`` is computed under the env's action masks.

    imitation's ``AdversarialTrainer`` computes ``log pi`` with ``policy.evaluate_actions(obs, acts)``, with no
    masks, for the expert's and the generator's rows; a generator that acts under masks (DecPPO reads them from the
    env) then has a different behaviour policy from the one in ``D = sigmoid(f - log pi)``. This subclass passes
    ``action_masks=mask_rule(obs)`` (joint masks from global observations, e.g. ``OnionSortingVecEnv.action_mask_rule``)
    to a policy that takes them. ``generator_reward="logit"`` also gives the generator the AIRL logit
    ``f - log pi`` (the paper's ``log D - log(1 - D)``, with the masked ``log pi`` of the current policy) instead of
    imitation's ``f``. Everything else is imitation's AIRL; ``benchmarks/imitation_airl.py`` measures it. DecAIRL
    does both (and uses the rollout's own log-probs) by default.

    :param mask_rule: ``global obs [B, obs_dim] -> joint masks [B, sum_i n_i]``
    :param generator_reward: ``"f"`` (imitation's) or ``"logit"`` (``f - log pi``)
    """
    if generator_reward not in ("f", "logit"):
        raise ValueError(f"generator_reward must be 'f' or 'logit', got {generator_reward!r}")
    require_imitation()
    from imitation.algorithms.adversarial.airl import AIRL

    class MaskedAIRL(AIRL):
        """imitation's AIRL with ``log pi`` under the env's action masks (see :func:`masked_airl`)."""

        def __init__(self, **kwargs: Any) -> None:
            super().__init__(**kwargs)
            if generator_reward == "logit":
                self.venv_wrapped.reward_fn = self._logit_reward  # type: ignore[attr-defined]

        def _get_log_policy_act_prob(self, obs_th: th.Tensor, acts_th: th.Tensor) -> th.Tensor | None:
            masks = np.asarray(mask_rule(obs_th.detach().cpu().numpy()), dtype=bool)
            _, log_prob, _ = self.policy.evaluate_actions(obs_th, acts_th, action_masks=masks)
            return log_prob

        def _logit_reward(self, obs: np.ndarray, acts: np.ndarray, next_obs: np.ndarray, dones: np.ndarray) -> np.ndarray:
            f = self.reward_train.predict_processed(obs, acts, next_obs, dones)
            with th.no_grad():
                obs_th = th.as_tensor(obs, device=self.gen_algo.device)
                acts_th = th.as_tensor(acts, device=self.gen_algo.device)
                log_pi = self._get_log_policy_act_prob(obs_th, acts_th)
            return f - log_pi.cpu().numpy().reshape(-1)  # type: ignore[union-attr]

    return MaskedAIRL


__all__ = [
    "MASK_KEY",
    "TIME_LIMIT_KEY",
    "RolloutInfoVecWrapper",
    "as_imitation_policy",
    "is_trajectory_like",
    "is_transitions_like",
    "joint_demos_from_imitation",
    "joint_demos_from_transitions",
    "make_imitation_reward_net",
    "masked_airl",
    "require_imitation",
    "reward_fn_of",
    "rollout_joint_demos",
    "to_imitation_transitions",
]
