"""Recording demonstrations: roll a policy or an expert out on a joint env and keep the team's transitions.

The expert's forms (an object with ``predict``, a plain callable, either answering joint actions or ``{agent:
actions}``) are brought to one by :mod:`sb3_decairl.common.expert_forms`, which evaluation shares; ``as_expert`` and
the earlier private names are still importable from here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.expert_forms import CallableExpert, as_expert, batched_joint_actions, joint_from_agents
from sb3_decairl.common.joint_env import agent_layout_of, as_vec_env, vec_env_mask_getter

if TYPE_CHECKING:
    from sb3_decairl.demos import JointDemos


def record_demos(
    cls: type[JointDemos],
    env: Any,
    policy: Any,
    n_pairs: int | None = None,
    n_episodes: int | None = None,
    seed: int | None = None,
    deterministic: bool = True,
    progress_bar: bool = False,
) -> JointDemos:
    """Roll out ``policy`` on a joint env and record the team's transitions.

    Recording stops as soon as either limit is reached. With ``n_episodes``, only complete episodes
    are kept; a ``VecEnv`` with ``k`` envs records ``(n_episodes + i) // k`` episodes in env ``i``
    (as SB3's ``evaluate_policy``), so short episodes are not favoured. With ``n_pairs``, exactly
    ``n_pairs`` rows are kept: episodes in the order they end, then the running ones in env order;
    an episode cut short has its last row marked ``dones=True, truncated=True``.
    Rewards come from the env; where the env has invalid-action masks, each row's joint mask is kept in
    ``action_masks``. Episode ends of a ``VecEnv`` take ``next_obs`` from
    ``infos[i]["terminal_observation"]`` and ``truncated`` from ``infos[i]["TimeLimit.truncated"]``.

    :param cls: the container to build (:class:`~sb3_decairl.demos.joint_demos.JointDemos`, or a subclass)
    :param env: a joint gymnasium env, a ``VecEnv`` of them, a PettingZoo ``ParallelEnv`` or a
        registered env id (see :func:`~sb3_decairl.common.joint_env.as_vec_env`)
    :param policy: the expert: anything with SB3's ``predict(obs, state=None, episode_start=None, deterministic=...)``
        on batched global observations (an expert, a model, a policy), or a plain callable ``obs -> actions``; either
        may return the joint actions (``[n_envs, joint_action_dim]``, the agents' actions side by side in the
        layout's order) or a PettingZoo-style dict ``{agent: actions}``
    :param n_pairs: number of state-action pairs to record
    :param n_episodes: number of complete episodes to record
    :param seed: seeds the env's first reset (``VecEnv.seed``); the same seed, env and policy give the
        same demonstrations. A stochastic policy must be seeded by the caller.
    :param deterministic: passed to ``predict``
    :param progress_bar: show a tqdm progress bar
    """
    if n_pairs is None and n_episodes is None:
        raise ValueError("record needs n_pairs or n_episodes (or both)")
    if n_pairs is not None and n_pairs < 1:
        raise ValueError(f"n_pairs must be at least 1, got {n_pairs}")
    if n_episodes is not None and n_episodes < 1:
        raise ValueError(f"n_episodes must be at least 1, got {n_episodes}")
    vec_env = as_vec_env(env)
    agent_layout = agent_layout_of(vec_env)
    policy = as_expert(policy)
    n_envs = vec_env.num_envs
    quota = None if n_episodes is None else np.array([(n_episodes + i) // n_envs for i in range(n_envs)])
    done_counts = np.zeros(n_envs, dtype=int)
    running: list[list[tuple[Any, ...]]] = [[] for _ in range(n_envs)]
    finished: list[list[tuple[Any, ...]]] = []
    finished_rows = 0
    bar = None
    if progress_bar:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_pairs if n_pairs is not None else n_episodes, unit="pairs" if n_pairs else "episodes")
    if seed is not None:
        vec_env.seed(seed)
    obs = vec_env.reset()
    state = None
    episode_start = np.ones(n_envs, dtype=bool)

    def enough() -> bool:
        if quota is not None and np.all(done_counts >= quota):
            return True
        if n_pairs is not None:
            active = sum(len(r) for i, r in enumerate(running) if quota is None or done_counts[i] < quota[i])
            return finished_rows + active >= n_pairs
        return False

    get_masks = vec_env_mask_getter(vec_env, agent_layout)
    while not enough():
        masks = get_masks() if get_masks is not None else np.ones((n_envs, 0), dtype=bool)
        actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        actions = batched_joint_actions(actions, n_envs, agent_layout)
        step_actions = actions if agent_layout.is_discrete else actions.astype(np.float32)
        new_obs, rewards, dones, infos = vec_env.step(step_actions)
        for i in range(n_envs):
            if quota is not None and done_counts[i] >= quota[i]:
                continue
            nxt = new_obs[i]
            trunc = False
            if dones[i]:
                nxt = infos[i].get("terminal_observation", nxt)
                trunc = bool(infos[i].get("TimeLimit.truncated", False))
            running[i].append(
                (obs[i].copy(), actions[i].copy(), np.asarray(nxt).copy(), float(rewards[i]), bool(dones[i]), trunc, masks[i].copy())
            )
            if bar is not None and n_pairs is not None:
                bar.update(1)
            if dones[i]:
                finished.append(running[i])
                finished_rows += len(running[i])
                running[i] = []
                done_counts[i] += 1
                if bar is not None and n_pairs is None:
                    bar.update(1)
        obs = new_obs
        episode_start = np.asarray(dones, dtype=bool)
    if bar is not None:
        bar.close()
    episodes = list(finished)
    if n_pairs is not None:
        episodes += [r for i, r in enumerate(running) if r and (quota is None or done_counts[i] < quota[i])]
    return _from_episode_rows(cls, episodes, agent_layout, n_pairs)


def _from_episode_rows(
    cls: type[JointDemos], episodes: list[list[tuple[Any, ...]]], agent_layout: AgentLayout, n_pairs: int | None
) -> JointDemos:
    rows: list[tuple[Any, ...]] = []
    ep_ids: list[int] = []
    ends: list[bool] = []
    truncs: list[bool] = []
    for k, episode in enumerate(episodes):
        if n_pairs is not None and len(rows) >= n_pairs:
            break
        take = episode if n_pairs is None else episode[: n_pairs - len(rows)]
        cut = len(take) < len(episode) or not take[-1][4]
        rows.extend(take)
        ep_ids.extend([k] * len(take))
        ends.extend([False] * (len(take) - 1) + [True])
        truncs.extend([False] * (len(take) - 1) + [cut or bool(take[-1][5])])
    obs, acts, next_obs, rewards, _, _, masks = (np.asarray(col) for col in zip(*rows))
    return cls(
        obs,
        acts,
        next_obs,
        np.asarray(ends),
        np.asarray(ep_ids, dtype=np.int64),
        agent_layout,
        rewards=rewards,
        truncated=np.asarray(truncs),
        action_masks=masks if masks.shape[1] > 0 else None,
    )


# the adapter's earlier home: the names stay importable from here
_CallableExpert = CallableExpert
_batched_actions = batched_joint_actions
_joint_from_agents = joint_from_agents

__all__ = ["as_expert", "record_demos"]
