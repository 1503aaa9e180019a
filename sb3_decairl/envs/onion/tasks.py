"""The onion line's experiments as reusable pieces: expert demonstrations, masks, the state sets of the
paper's measures (expert-reachable states, the 2,304 combinations) and the docs/design.md, 6 evaluation suite.

The command line, the quickstart and the benchmarks compose these, so a number printed by
``sb3-decairl evaluate`` and one in ``benchmarks/results/`` mean the same thing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import layout_of_parallel_env
from sb3_decairl.evaluation import adverse_interactions, evaluate_team, lba
from sb3_decairl.common.perception import PerceivingPolicy
from sb3_decairl.envs.onion import model as onion_model
from sb3_decairl.envs.onion.model import joint_action_masks as onion_action_masks
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.envs.onion.env import (
    OnionSortingEnv,
    OnionSortingExpert,
    make_joint_onion_sorting_env,
    perceive_global_state,
)

PolicyLike = Any
#: the onion line's agents, in the joint env's order
ONION_AGENTS = ("robot", "human")


def onion_perceiving_team(policy: PolicyLike, eps: float, seed: int | None = None) -> dict[str, PolicyLike]:
    """Each agent acting on its own perception of the global state (the other's prediction mislabelled w.p. ``eps``)."""
    return {
        agent: PerceivingPolicy(
            policy,
            lambda obs, rng, agent=agent: perceive_global_state(obs, observer=agent, eps=eps, rng=rng),
            seed=None if seed is None else seed + i,
        )
        for i, agent in enumerate(ONION_AGENTS)
    }


def record_onion_demos(n_episodes: int = 40, n_pairs: int | None = None, seed: int = 0, n_envs: int = 8) -> JointDemos:
    """Demonstrations of the optimal team (``OnionSortingExpert``) on the reference onion line.

    The paper's set is 40 episodes of about 650 pairs (~25,000 pairs); reference-mode episodes last
    up to 100 steps, so ``n_pairs`` is the way to ask for a given size.
    """
    env = OnionSortingVecEnv(n_envs, seed=seed)
    return JointDemos.record(env, OnionSortingExpert(), n_pairs=n_pairs, n_episodes=n_episodes if n_pairs is None else None, seed=seed)


def onion_reachable_states() -> tuple[np.ndarray, np.ndarray]:
    """Every joint state the expert team reaches (global obs) and the expert's joint actions there.

    A decentralized policy with LBA 1.0 on these states acts as the expert on every reachable local state.
    """
    expert = OnionSortingExpert()
    states = onion_model.JOINT_OBS[expert.reachable_state_indices()]
    return states, expert.predict(states)[0]


def _is_interaction(obs: np.ndarray) -> np.ndarray:
    """The interaction flag of each joint state (both agents carry the same flag: read the robot's)."""
    return np.asarray(obs)[:, onion_model.LOCAL_OBS_DIM - 1] > 0.5


def onion_static_metrics(
    policy: PolicyLike, demos: JointDemos | None = None, eps: float = 0.0, seed: int = 0
) -> dict[str, Any]:
    """LBA and adverse-interaction counts of ``policy`` on fixed state sets (no rollouts).

    - ``lba_demo_<agent>``: against the demonstrated actions on the demonstration states (paper Fig. 6)
    - ``lba_reachable_<agent>``: against the optimal policy on every joint state the expert reaches
    - ``lba_valid_<agent>``: against the optimal policy on every valid joint state
    - ``adverse_combinations``: interaction states among the 2,304 (onion, eef, prediction) combinations
      where both agents act; ``adverse_reachable``: the same over the reachable joint states

    With ``eps > 0`` each agent sees the states through its perception (the other's prediction mislabelled).
    """
    expert = OnionSortingExpert()
    agent_layout = _onion_layout()
    acting: PolicyLike = onion_perceiving_team(policy, eps, seed) if eps > 0 else policy
    out: dict[str, Any] = {}
    sets = {
        "reachable": onion_model.JOINT_OBS[expert.reachable_state_indices()],
        "valid": onion_model.valid_joint_states(),
    }
    for name, states in sets.items():
        masks = onion_action_masks(states)
        for agent, value in lba(acting, states, agent_layout=agent_layout, expert=expert, action_masks=masks).items():
            out[f"lba_{name}_{agent}"] = value
    if demos is not None:
        masks = onion_action_masks(demos.obs)
        for agent, value in lba(acting, demos.obs, expert_actions=demos.acts, agent_layout=agent_layout, action_masks=masks).items():
            out[f"lba_demo_{agent}"] = value
    combos = onion_model.all_joint_combinations()
    out["adverse_combinations"] = adverse_interactions(
        acting, combos, agent_layout, _is_interaction, action_masks=onion_action_masks(combos)
    )
    out["adverse_reachable"] = adverse_interactions(
        acting, sets["reachable"], agent_layout, _is_interaction, action_masks=onion_action_masks(sets["reachable"])
    )
    return out


def evaluate_onion(
    policy: PolicyLike,
    demos: JointDemos | None = None,
    n_episodes: int = 100,
    eps: float = 0.3,
    seed: int = 0,
    n_envs: int = 16,
) -> dict[str, dict[str, Any]]:
    """The docs/design.md, 6 metrics on the onion line, without and with perception noise ``eps``.

    Returns ``{"clean": {...}, "noisy": {...}}``; each holds the static metrics of
    :func:`onion_static_metrics`, the rollout metrics of ``evaluate_team`` (reward, steps, adverse
    interactions per episode) and batch-mode team precision/recall with the human following the expert
    and the robot following ``policy`` (paper Table 2).
    """
    results: dict[str, dict[str, Any]] = {}
    expert = OnionSortingExpert()
    for label, noise in (("clean", 0.0), ("noisy", eps)):
        team = onion_perceiving_team(policy, noise, seed) if noise > 0 else policy
        row = onion_static_metrics(policy, demos, eps=noise, seed=seed)
        rollout = evaluate_team(
            OnionSortingVecEnv(n_envs, seed=seed),
            team,
            n_episodes=n_episodes,
            seed=seed,
            use_action_masks=True,
            vec_adverse=lambda venv: venv.last_adverse,
        )
        row.update({k: v for k, v in rollout.items() if not isinstance(v, np.ndarray)})
        row["episode_rewards"] = rollout["rewards"].tolist()
        robot = team["robot"] if isinstance(team, Mapping) else policy
        mixed = {"robot": robot, "human": expert}
        batch = evaluate_team(
            onion_batch_vec_env(n_envs),
            mixed,
            n_episodes=max(5, n_episodes // 10),
            seed=seed + 1,  # other episodes than the team's evaluation above
            use_action_masks=True,
        )
        row["team_precision"] = batch.get("precision", float("nan"))
        row["team_recall"] = batch.get("recall", float("nan"))
        results[label] = row
    return results


def onion_batch_vec_env(n_envs: int = 4, n_onions: int = 10) -> DummyVecEnv:
    """Batch-mode onion line (sessions of ``n_onions`` with hidden quality) as a monitored ``DummyVecEnv``."""
    return DummyVecEnv([lambda: Monitor(make_joint_onion_sorting_env(mode="batch", n_onions=n_onions))] * n_envs)


def _onion_layout() -> AgentLayout:
    return layout_of_parallel_env(OnionSortingEnv())
