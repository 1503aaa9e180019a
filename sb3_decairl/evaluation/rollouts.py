"""Rolling a team out for whole episodes and measuring it: reward, steps, adverse interactions, batch counts.

The team is any form an expert for ``JointDemos.record`` takes, or a dict ``{agent: policy}`` that may mix agents'
``LocalPolicy`` objects with experts (see :mod:`sb3_decairl.evaluation.predictions`); perception noise comes in as an
argument and is applied to what the policies see, never to the env's true state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from sb3_decairl.common.joint_env import agent_layout_of, as_vec_env, vec_env_mask_getter
from sb3_decairl.evaluation.adverse import count_adverse
from sb3_decairl.evaluation.precision_recall import COUNT_KEYS, team_precision_recall
from sb3_decairl.evaluation.predictions import PolicyLike, joint_predict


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
    :param policy: the team: an object with SB3's ``predict`` on batched global observations (a model, an expert,
        :class:`~sb3_decairl.evaluation.random_team.RandomTeam`) or a plain callable ``obs -> actions``, either
        answering joint actions ``[B, joint_action_dim]`` or ``{agent: actions}`` (the forms ``JointDemos.record``
        takes); or ``{agent: policy}``, each agent's part from its own policy, which is one of those forms or that
        agent's ``LocalPolicy`` (fed the agent's local observation and its part of the masks; see
        :func:`~sb3_decairl.evaluation.predictions.joint_predict`)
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
    agent_layout = agent_layout_of(vec_env)
    get_masks = vec_env_mask_getter(vec_env, agent_layout) if use_action_masks else None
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
            policy, _perceived(obs, perception, rng), agent_layout, state=state, episode_start=episode_start,
            deterministic=deterministic, action_masks=None if get_masks is None else get_masks(),
        )
        obs, rewards, dones, infos = vec_env.step(actions if agent_layout.is_discrete else actions.astype(np.float32))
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


__all__ = ["evaluate_team"]
