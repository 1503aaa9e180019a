"""How well a learned team does: LBA, adverse interactions, team precision/recall, rollouts, significance.

Everything here is generic: facts of a domain (its evaluation states, which states are interaction
states, its expert, its perception noise) come in as arguments. A policy is anything with SB3's
``predict(obs, state=None, episode_start=None, deterministic=...) -> (joint_actions, state)`` on
batched global observations; wherever a policy is taken, a dict ``{agent: policy}`` may be given
instead: each of those policies is asked for a joint action and only its own agent's part is kept
(e.g. the human follows the expert and the robot the learned policy).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import agent_layout_of, as_vec_env, vec_env_mask_getter

PolicyLike = Any
#: Keys of the batch-mode counts read from the env's infos by :func:`evaluate_team`.
COUNT_KEYS = ("tp", "fp", "tn", "fn")


# ---------------------------------------------------------------------- prediction helpers
def accepts_action_masks(policy: Any) -> bool:
    """Whether ``policy.predict`` takes an ``action_masks`` argument."""
    try:
        params = inspect.signature(policy.predict).parameters
    except (TypeError, ValueError):
        return False
    return "action_masks" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def _predict_one(
    policy: Any,
    obs: np.ndarray,
    layout: AgentLayout,
    state: Any,
    episode_start: np.ndarray | None,
    deterministic: bool,
    action_masks: np.ndarray | None,
) -> tuple[np.ndarray, Any]:
    kwargs: dict[str, Any] = {"state": state, "episode_start": episode_start, "deterministic": deterministic}
    if action_masks is not None and accepts_action_masks(policy):
        kwargs["action_masks"] = action_masks
    actions, new_state = policy.predict(obs, **kwargs)
    arr = np.asarray(actions)
    try:
        arr = arr.reshape(obs.shape[0], layout.joint_action_dim)
    except ValueError as exc:
        raise ValueError(
            f"policy.predict returned actions of shape {np.asarray(actions).shape}; expected "
            f"[{obs.shape[0]}, {layout.joint_action_dim}] joint actions for agents {layout.agents}"
        ) from exc
    return arr, new_state


def joint_predict(
    policy: PolicyLike | Mapping[str, PolicyLike],
    obs: np.ndarray,
    layout: AgentLayout,
    state: Any = None,
    episode_start: np.ndarray | None = None,
    deterministic: bool = True,
    action_masks: np.ndarray | None = None,
) -> tuple[np.ndarray, Any]:
    """Joint actions ``[B, joint_action_dim]`` of a joint policy or of a per-agent dict of policies.

    :param policy: a policy with SB3's ``predict``, or ``{agent: policy}`` with one entry per agent of
        the layout; each dict policy predicts a joint action and only its agent's part is used
    :param obs: global observations ``[B, global_obs_dim]``
    :param layout: the agent layout
    :param state: recurrent state (a dict per agent for a dict of policies)
    :param episode_start: episode starts ``[B]``
    :param deterministic: most likely actions
    :param action_masks: optional joint masks ``[B, sum(n_i)]``, passed to policies whose ``predict``
        takes ``action_masks`` (sb3-contrib)
    :return: joint actions and the new state
    """
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim == 1:
        obs = obs[None]
    layout.check_obs(obs)
    if not isinstance(policy, Mapping):
        return _predict_one(policy, obs, layout, state, episode_start, deterministic, action_masks)
    missing = [a for a in layout.agents if a not in policy]
    extra = [a for a in policy if a not in layout.agents]
    if missing or extra:
        raise ValueError(f"the policy dict must have one policy per agent {layout.agents}; missing {missing}, unexpected {extra}")
    states = dict(state) if isinstance(state, Mapping) else {}
    out = np.zeros((obs.shape[0], layout.joint_action_dim), dtype=np.int64 if layout.is_discrete else np.float32)
    cache: dict[int, tuple[np.ndarray, Any]] = {}
    for agent, sl in zip(layout.agents, layout.action_slices):
        pol = policy[agent]
        if id(pol) not in cache:
            cache[id(pol)] = _predict_one(
                pol, obs, layout, states.get(agent), episode_start, deterministic, action_masks
            )
        actions, new_state = cache[id(pol)]
        out[:, sl] = actions[:, sl]
        states[agent] = new_state
    return out, states


def _resolve_layout(policy: Any, layout: AgentLayout | None) -> AgentLayout:
    if layout is not None:
        return layout
    try:
        return agent_layout_of(policy)
    except ValueError as error:
        raise TypeError("pass layout= (the policy does not expose an agent_layout)") from error


# ---------------------------------------------------------------------- LBA
def lba(
    policy: PolicyLike | Mapping[str, PolicyLike],
    obs: np.ndarray,
    expert_actions: np.ndarray | None = None,
    layout: AgentLayout | None = None,
    action_masks: np.ndarray | None = None,
    *,
    expert: PolicyLike | None = None,
    atol: float | None = None,
) -> dict[str, float]:
    """Learned behaviour accuracy per agent: the fraction of states where the policy's most likely action
    equals the expert's.

    :param policy: the learned policy (or ``{agent: policy}``); asked with ``deterministic=True``
    :param obs: evaluation states, global observations ``[B, global_obs_dim]`` (e.g. the demonstration
        states, or every valid state of a small domain)
    :param expert_actions: the expert's joint actions on ``obs`` ``[B, joint_action_dim]``
    :param layout: the agent layout (taken from ``policy.agent_layout`` when not given)
    :param action_masks: optional joint action masks for the learned policy (and the expert)
    :param expert: instead of ``expert_actions``, an expert policy asked on ``obs`` (deterministic)
    :param atol: Box agents only: an action matches when every component is within ``atol`` of the
        expert's. LBA is defined for Discrete agents; Box agents need an explicit ``atol``.
    :return: ``{agent: accuracy in [0, 1]}``
    """
    layout = _resolve_layout(policy, layout)
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim != 2 or obs.shape[0] == 0:
        raise ValueError(f"obs must be a non-empty batch [B, {layout.global_obs_dim}], got shape {obs.shape}")
    layout.check_obs(obs, "obs")
    if not layout.is_discrete and atol is None:
        raise ValueError(
            "LBA compares discrete actions; for Box agents pass atol= (a match is every component within atol)"
        )
    if (expert_actions is None) == (expert is None):
        raise ValueError("give exactly one of expert_actions or expert")
    if expert is not None:
        expert_actions, _ = joint_predict(expert, obs, layout, deterministic=True, action_masks=action_masks)
    expert_actions = np.asarray(expert_actions)
    if expert_actions.ndim == 1 and layout.joint_action_dim == 1:
        expert_actions = expert_actions[:, None]
    if expert_actions.shape != (obs.shape[0], layout.joint_action_dim):
        raise ValueError(
            f"expert_actions must have shape [{obs.shape[0]}, {layout.joint_action_dim}], got {expert_actions.shape}"
        )
    actions, _ = joint_predict(policy, obs, layout, deterministic=True, action_masks=action_masks)
    out = {}
    for agent, sl in zip(layout.agents, layout.action_slices):
        if layout.is_discrete:
            match = actions[:, sl][:, 0] == expert_actions[:, sl][:, 0]
        else:
            match = np.all(np.abs(actions[:, sl] - expert_actions[:, sl]) <= atol, axis=1)
        out[agent] = float(np.mean(match))
    return out


# ---------------------------------------------------------------------- adverse interactions
def _noop_per_agent(layout: AgentLayout, noop_action: int | Mapping[str, int]) -> list[int]:
    if isinstance(noop_action, Mapping):
        missing = [a for a in layout.agents if a not in noop_action]
        if missing:
            raise ValueError(f"noop_action has no entry for agents {missing}")
        return [int(noop_action[a]) for a in layout.agents]
    return [int(noop_action)] * layout.n_agents


def adverse_interaction_mask(
    policy: PolicyLike | Mapping[str, PolicyLike],
    joint_states: np.ndarray,
    layout: AgentLayout,
    is_interaction: Callable[[np.ndarray], np.ndarray] | np.ndarray,
    noop_action: int | Mapping[str, int] = 0,
    action_masks: np.ndarray | None = None,
    deterministic: bool = True,
) -> np.ndarray:
    """Per joint state, whether it is an adverse interaction: an interaction state in which no agent
    waits (every agent's action differs from its noop; for two agents: both act).

    See :func:`adverse_interactions` for the parameters. :return: bool ``[B]``
    """
    if not layout.is_discrete:
        raise ValueError("adverse interactions over joint states need Discrete agents (a noop action)")
    states = np.asarray(joint_states, dtype=np.float32)
    if states.ndim != 2:
        raise ValueError(f"joint_states must have shape [B, {layout.global_obs_dim}], got {states.shape}")
    layout.check_obs(states, "joint_states")
    flags = np.asarray(is_interaction(states) if callable(is_interaction) else is_interaction)
    if flags.shape != (states.shape[0],):
        raise ValueError(f"is_interaction must give one bool per state, shape [{states.shape[0]}], got {flags.shape}")
    actions, _ = joint_predict(policy, states, layout, deterministic=deterministic, action_masks=action_masks)
    noops = np.asarray(_noop_per_agent(layout, noop_action))
    all_act = np.all(actions != noops[None, :], axis=1)
    return flags.astype(bool) & all_act


def adverse_interactions(
    policy: PolicyLike | Mapping[str, PolicyLike],
    joint_states: np.ndarray,
    layout: AgentLayout,
    is_interaction: Callable[[np.ndarray], np.ndarray] | np.ndarray,
    noop_action: int | Mapping[str, int] = 0,
    action_masks: np.ndarray | None = None,
    deterministic: bool = True,
) -> int:
    """Count the joint states that are interaction states in which both agents act (neither waits).

    Onion sorting: over its 2,304 joint combinations of (onion, eef, prediction) per agent.

    :param policy: the team policy (or ``{agent: policy}``)
    :param joint_states: global observations ``[B, global_obs_dim]``
    :param layout: the agent layout (Discrete agents)
    :param is_interaction: a callable on the batch of states returning bool ``[B]``, or that array
    :param noop_action: the waiting action, one for all agents or ``{agent: action}``
    :param action_masks: optional joint action masks passed to the policy
    :param deterministic: use the policy's most likely actions
    """
    return int(
        adverse_interaction_mask(
            policy, joint_states, layout, is_interaction, noop_action, action_masks, deterministic
        ).sum()
    )


def count_adverse(info: Mapping[str, Any], adverse_key: str | Callable[[Mapping[str, Any]], Any] | None = "adverse") -> int:
    """Adverse interactions of one env step, read from the joint env's ``info``.

    With a string key, the step counts the largest value found under that key in ``info`` itself and in
    each agent's ``info["agents"][agent]`` (``True`` counts 1; a flag that both agents report counts
    once; an integer count, e.g. contacts, counts as is). With a callable, its result ``info -> bool/int``.
    ``None`` counts nothing.
    """
    if adverse_key is None:
        return 0
    if callable(adverse_key):
        return int(adverse_key(info))
    values = []
    if adverse_key in info:
        values.append(info[adverse_key])
    agents = info.get("agents")
    if isinstance(agents, Mapping):
        for agent_info in agents.values():
            if isinstance(agent_info, Mapping) and adverse_key in agent_info:
                values.append(agent_info[adverse_key])
    return int(max((int(np.sum(v)) for v in values), default=0))


def _read_counts(info: Mapping[str, Any], keys: Sequence[str]) -> dict[str, float]:
    """Batch-mode counts of a step: top-level ``info[key]``, else the first agent info holding the key."""
    found: dict[str, float] = {}
    agents = info.get("agents") if isinstance(info.get("agents"), Mapping) else {}
    for key in keys:
        if key in info:
            found[key] = float(info[key])
            continue
        for agent_info in agents.values():
            if isinstance(agent_info, Mapping) and key in agent_info:
                found[key] = float(agent_info[key])
                break
    return found


# ---------------------------------------------------------------------- precision / recall
def team_precision_recall(
    tp: float | Sequence[Mapping[str, float]] = 0,
    fp: float = 0,
    tn: float = 0,
    fn: float = 0,
) -> dict[str, Any]:
    """Team sorting precision ``TP / (TP + FP)`` and recall ``TP / (TP + FN)``.

    :param tp: true positives (blemished onions in the bin), or a sequence of per-session count dicts
        with keys ``"tp", "fp", "tn", "fn"`` (missing keys count 0), summed over the sessions
    :param fp: false positives (good onions in the bin)
    :param tn: true negatives (good onions left on the conveyor)
    :param fn: false negatives (blemished onions left on the conveyor)
    :return: ``{"precision", "recall", "counts": {"tp", "fp", "tn", "fn"}}``; a ratio with a zero
        denominator (nothing binned, or nothing blemished) is ``nan``, not 0
    """
    if isinstance(tp, Sequence) and not isinstance(tp, str):
        sessions = list(tp)
        counts = {k: float(sum(float(s.get(k, 0)) for s in sessions)) for k in COUNT_KEYS}
    else:
        counts = {"tp": float(tp), "fp": float(fp), "tn": float(tn), "fn": float(fn)}
    for key, value in counts.items():
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"count {key} must be a finite non-negative number, got {value}")
    precision = counts["tp"] / (counts["tp"] + counts["fp"]) if counts["tp"] + counts["fp"] > 0 else math.nan
    recall = counts["tp"] / (counts["tp"] + counts["fn"]) if counts["tp"] + counts["fn"] > 0 else math.nan
    return {"precision": precision, "recall": recall, "counts": counts}


# ---------------------------------------------------------------------- rollouts
def evaluate_team(
    env: Any,
    policy: PolicyLike | Mapping[str, PolicyLike],
    n_episodes: int = 100,
    seed: int | None = None,
    perception: Callable[[np.ndarray, np.random.Generator], np.ndarray] | None = None,
    deterministic: bool = True,
    adverse_key: str | Callable[[Mapping[str, Any]], Any] | None = "adverse",
    progress_bar: bool = False,
    use_action_masks: bool = False,
    count_keys: Sequence[str] = COUNT_KEYS,
    count_mode: str = "last",
    vec_adverse: Callable[[Any], np.ndarray] | None = None,
) -> dict[str, Any]:
    """Roll out the team for ``n_episodes`` episodes and measure it.

    A ``VecEnv`` of ``k`` envs runs episodes in parallel; env ``i`` contributes exactly
    ``(n_episodes + i) // k`` episodes (as SB3's ``evaluate_policy``), so short episodes are not
    favoured. Rewards are the env's step rewards summed (pass an env without reward normalization).

    :param env: a joint gymnasium env, a ``VecEnv`` of them, a ``ParallelEnv`` or an env id
    :param policy: a joint policy, or ``{agent: policy}`` (each agent's part from its own policy)
    :param n_episodes: number of complete episodes
    :param seed: seeds the env (``VecEnv.seed``) and the perception rng ``np.random.default_rng(seed)``
    :param perception: ``(global_obs_batch, rng) -> perceived_obs_batch``, applied to the observations
        before the policy sees them (the env keeps the true state): evaluation with perception noise
    :param deterministic: the policy's most likely actions
    :param adverse_key: how a step's adverse interactions are read from its info (see :func:`count_adverse`)
    :param progress_bar: show a tqdm bar over episodes
    :param use_action_masks: pass the env's ``action_masks()`` to the policies
    :param count_keys: batch-mode counts read from the infos when present (top-level ``info[key]``,
        else the first agent info with the key)
    :param count_mode: ``"last"`` (default): the infos hold running totals of the episode (as the onion
        env's batch mode does) and the episode's count is the value at its last step; ``"sum"``: the
        infos hold per-step increments, summed over the episode
    :param vec_adverse: for VecEnvs that report adverse interactions outside the infos: called after
        every step with the VecEnv, returns per-env counts ``[n_envs]`` used instead of ``adverse_key``
        (e.g. ``lambda venv: venv.last_adverse``)
    :return: per-episode arrays ``"rewards"``, ``"steps"``, ``"adverse"`` and, when the env reports
        them, one per count key (``"tp"``...); summaries ``"mean_reward"``, ``"std_reward"``,
        ``"mean_steps"``, ``"std_steps"``, ``"mean_adverse"``, ``"std_adverse"``, ``"n_episodes"``; and
        when all of tp/fp/tn/fn are present, ``"precision"`` and ``"recall"`` over all episodes
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be at least 1, got {n_episodes}")
    if count_mode not in ("last", "sum"):
        raise ValueError(f"count_mode must be 'last' or 'sum', got {count_mode!r}")
    vec_env = as_vec_env(env)
    layout = agent_layout_of(vec_env)
    get_masks = vec_env_mask_getter(vec_env, layout) if use_action_masks else None
    if use_action_masks and get_masks is None:
        raise ValueError("use_action_masks=True but the env offers no action masks")
    tally = _EpisodeTally(vec_env.num_envs, n_episodes, count_keys, count_mode)
    rng = np.random.default_rng(seed)
    bar = None
    if progress_bar:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_episodes, unit="episodes")
    if seed is not None:
        vec_env.seed(seed)
    obs = vec_env.reset()
    state = None
    episode_start = np.ones(vec_env.num_envs, dtype=bool)
    while not tally.complete:
        actions, state = joint_predict(
            policy, _perceived(obs, perception, rng), layout, state=state, episode_start=episode_start,
            deterministic=deterministic, action_masks=None if get_masks is None else get_masks(),
        )
        obs, rewards, dones, infos = vec_env.step(actions if layout.is_discrete else actions.astype(np.float32))
        step_adverse = None
        if vec_adverse is not None:
            step_adverse = np.asarray(vec_adverse(vec_env)).reshape(vec_env.num_envs).astype(np.int64)
        finished = tally.add_step(rewards, dones, infos, step_adverse, adverse_key)
        if bar is not None:
            bar.update(finished)
        episode_start = np.asarray(dones, dtype=bool)
    if bar is not None:
        bar.close()
    return tally.summary()


def _perceived(
    obs: np.ndarray, perception: Callable[[np.ndarray, np.random.Generator], np.ndarray] | None, rng: np.random.Generator
) -> np.ndarray:
    """What the policies see: the observations through ``perception`` (the env keeps the true state)."""
    if perception is None:
        return obs
    seen = np.asarray(perception(np.array(obs, dtype=np.float32, copy=True), rng), dtype=np.float32)
    if seen.shape != obs.shape:
        raise ValueError(f"perception must keep the observation shape {obs.shape}, got {seen.shape}")
    return seen


class _EpisodeTally:
    """Running per-env totals (reward, steps, adverse interactions, batch counts) and the finished episodes.

    Env ``i`` contributes exactly ``(n_episodes + i) // n_envs`` episodes, as SB3's ``evaluate_policy``.
    """

    def __init__(self, n_envs: int, n_episodes: int, count_keys: Sequence[str], count_mode: str) -> None:
        self.quota = np.array([(n_episodes + i) // n_envs for i in range(n_envs)])
        self.done_counts = np.zeros(n_envs, dtype=int)
        self.count_keys = count_keys
        self.count_mode = count_mode
        self.current = [self._fresh() for _ in range(n_envs)]
        self.episodes: list[dict[str, Any]] = []

    @staticmethod
    def _fresh() -> dict[str, Any]:
        return {"reward": 0.0, "steps": 0, "adverse": 0, "counts": {}}

    @property
    def complete(self) -> bool:
        return bool(np.all(self.done_counts >= self.quota))

    def add_step(
        self,
        rewards: np.ndarray,
        dones: np.ndarray,
        infos: Sequence[Mapping[str, Any]],
        step_adverse: np.ndarray | None,
        adverse_key: str | Callable[[Mapping[str, Any]], Any] | None,
    ) -> int:
        """Add one step of every env still short of its quota; return how many episodes it finished."""
        finished = 0
        for i, cur in enumerate(self.current):
            if self.done_counts[i] >= self.quota[i]:
                continue
            cur["reward"] += float(rewards[i])
            cur["steps"] += 1
            cur["adverse"] += int(step_adverse[i]) if step_adverse is not None else count_adverse(infos[i], adverse_key)
            for key, value in _read_counts(infos[i], self.count_keys).items():
                cur["counts"][key] = value + (cur["counts"].get(key, 0.0) if self.count_mode == "sum" else 0.0)
            if dones[i]:
                self.episodes.append(cur)
                self.current[i] = self._fresh()
                self.done_counts[i] += 1
                finished += 1
        return finished

    def summary(self) -> dict[str, Any]:
        """Per-episode arrays, their means and standard deviations, and precision/recall when counted."""
        result: dict[str, Any] = {
            "rewards": np.asarray([e["reward"] for e in self.episodes]),
            "steps": np.asarray([e["steps"] for e in self.episodes]),
            "adverse": np.asarray([e["adverse"] for e in self.episodes]),
            "n_episodes": len(self.episodes),
        }
        for name, key in (("reward", "rewards"), ("steps", "steps"), ("adverse", "adverse")):
            result[f"mean_{name}"] = float(np.mean(result[key]))
            result[f"std_{name}"] = float(np.std(result[key]))
        counts = [e["counts"] for e in self.episodes]
        present = [k for k in self.count_keys if any(k in c for c in counts)]
        for key in present:
            result[key] = np.asarray([c.get(key, 0.0) for c in counts])
        if all(k in present for k in COUNT_KEYS):
            pr = team_precision_recall(*(float(result[k].sum()) for k in COUNT_KEYS))
            result["precision"], result["recall"] = pr["precision"], pr["recall"]
        return result


# ---------------------------------------------------------------------- significance and reporting
def wilcoxon_rank_sum(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Wilcoxon rank-sum test between two samples (``scipy.stats.ranksums``, two-sided).

    Identical or constant samples give statistic 0 and p-value 1 (no evidence of a difference).

    :return: ``{"statistic", "pvalue", "n_a", "n_b"}``
    """
    x = np.asarray(a, dtype=np.float64).reshape(-1)
    y = np.asarray(b, dtype=np.float64).reshape(-1)
    for name, arr in (("a", x), ("b", y)):
        if arr.size == 0:
            raise ValueError(f"sample {name} is empty")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"sample {name} contains NaN or inf")
    pooled = np.concatenate([x, y])
    if np.all(pooled == pooled[0]):
        statistic, pvalue = 0.0, 1.0
    else:
        res = stats.ranksums(x, y)
        statistic, pvalue = float(res.statistic), float(res.pvalue)
    return {"statistic": statistic, "pvalue": pvalue, "n_a": int(x.size), "n_b": int(y.size)}


def _is_scalar(value: Any) -> bool:
    return isinstance(value, (int, float, str, np.integer, np.floating, np.bool_)) or (
        isinstance(value, np.ndarray) and value.ndim == 0
    )


def _format_value(value: Any, precision: int) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    v = float(value)
    return "nan" if math.isnan(v) else f"{v:.{precision}f}"


def format_table(
    rows: Mapping[str, Mapping[str, Any]], columns: Sequence[str] | None = None, precision: int = 3
) -> str:
    """A plain-text table: one row per name (e.g. a method), one column per metric.

    Non-scalar values (per-episode arrays, nested dicts) are skipped; a missing value prints ``-``.

    :param rows: ``{row name: {metric: value}}``, e.g. ``{"DecAIRL": evaluate_team(...)}``
    :param columns: the metrics to show, in order (default: every scalar metric, in first-seen order)
    :param precision: decimals for floats
    """
    if columns is None:
        columns = []
        for metrics in rows.values():
            for key, value in metrics.items():
                if _is_scalar(value) and key not in columns:
                    columns.append(key)
    header = ["", *columns]
    body = [
        [str(name)]
        + [
            _format_value(metrics[c], precision) if c in metrics and _is_scalar(metrics[c]) else "-"
            for c in columns
        ]
        for name, metrics in rows.items()
    ]
    widths = [max(len(r[j]) for r in [header, *body]) for j in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(
            cell.ljust(w) if j == 0 else cell.rjust(w) for j, (cell, w) in enumerate(zip(cells, widths))
        ).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), sep, *(line(r) for r in body)])


__all__ = [
    "COUNT_KEYS",
    "adverse_interaction_mask",
    "adverse_interactions",
    "count_adverse",
    "evaluate_team",
    "format_table",
    "joint_predict",
    "lba",
    "team_precision_recall",
    "wilcoxon_rank_sum",
]
