"""Is a learned reward a reward? Checks of an adversarial trainer's learned ``g(s, a)`` against its demonstrations.

:func:`reward_quality` asks three things of a trainer with a ``reward(obs, acts)`` (DecAIRL and its baselines):

* **ranking**: on demonstration states, does ``g`` score the expert's joint action above the alternatives (for
  Discrete agents every other valid joint action, or a uniform draw of them where there are many; for Box agents
  uniformly random joint actions in the action space);
* **the learned reward's classifier** ``sigmoid(f - log pi)`` (DecAIRL's separate reward net by default, the
  discriminator's where the learned reward is the discriminator's): the share of expert rows (the demonstrations'
  transitions) it labels expert, and, given an env, the share of the learner's own transitions it labels generated;
* **agreement with a true reward**, where the user has one: Spearman's rank correlation of ``g`` with it over the
  expert's and the alternative actions on the same states.

A reward that passes the ranking on nearly every state and trains a fresh learner (``benchmarks/reward_transfer.py``)
can be trusted as a reward; one that fails it is, at best, a discriminator.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from scipy.stats import spearmanr
from stable_baselines3.common.vec_env import VecEnv

from sb3_decairl.common.joint_env import as_vec_env
from sb3_decairl.common.uniform_actions import uniform_joint_actions, valid_actions
from sb3_decairl.demos import JointDemos

__all__ = ["alternative_actions", "discriminator_accuracy", "expert_ranking", "reward_quality"]

#: joint actions enumerated in full up to this many; above it a uniform draw of this many valid ones
MAX_DISCRETE_ALTERNATIVES = 256


def alternative_actions(
    agent_layout: Any, acts: np.ndarray, masks: np.ndarray | None, n_random: int, rng: np.random.Generator
) -> np.ndarray:
    """Alternatives to each expert joint action, ``[B, K, joint_action_dim]``.

    Discrete agents: every valid joint action other than the expert's (valid under ``masks``, joint ``[B, sum_i
    n_i]``), padded by repeating one of them where states have fewer (a state with no alternative repeats the
    expert's own, which then counts as a tie); where the joint actions number more than
    :data:`MAX_DISCRETE_ALTERNATIVES`, that many drawn uniformly per agent under the masks. Box agents: ``n_random``
    joint actions drawn uniformly in each agent's action box.
    """
    n = len(acts)
    if not agent_layout.is_discrete:
        return uniform_joint_actions(agent_layout, None, n, n_random, rng)
    dims = list(agent_layout.action_dims)
    if int(np.prod(dims)) <= MAX_DISCRETE_ALTERNATIVES:
        offsets = np.cumsum([0, *dims[:-1]])
        valid = valid_actions(agent_layout, masks, n)
        joint = np.array(list(itertools.product(*[range(d) for d in dims])), dtype=np.int64)  # [J, n_agents]
        ok = np.all(valid[:, offsets[None, :] + joint], axis=-1)  # [B, J]
        ok &= ~np.all(joint[None, :, :] == acts[:, None, :], axis=-1)
        k = max(int(ok.sum(axis=1).max()), 1)
        out = np.repeat(acts[:, None, :], k, axis=1).astype(np.int64)
        for i in range(n):
            choices = joint[ok[i]]
            if len(choices):
                out[i, : len(choices)] = choices
                out[i, len(choices):] = choices[0]
        return out
    return uniform_joint_actions(agent_layout, masks, n, MAX_DISCRETE_ALTERNATIVES, rng)


def expert_ranking(
    reward: Callable[[np.ndarray, np.ndarray], np.ndarray],
    agent_layout: Any,
    obs: np.ndarray,
    acts: np.ndarray,
    masks: np.ndarray | None,
    n_random: int,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """How ``reward(obs, acts)`` ranks the expert's joint actions ``acts`` at ``obs`` against
    :func:`alternative_actions`.

    :return: ``expert_ranked_first`` (share of states where the expert's action scores above every alternative),
        ``expert_above_alternative`` (share of (state, alternative) pairs it scores above), ``n_alternatives``, and
        the scores themselves (``g_expert [B]``, ``g_alternatives [B, K]``, ``alternatives [B, K, k]``)
    """
    alts = alternative_actions(agent_layout, acts, masks, n_random, rng)
    k = alts.shape[1]
    g_expert = np.asarray(reward(obs, acts), dtype=np.float64).reshape(-1)
    g_alts = np.asarray(reward(np.repeat(obs, k, axis=0), alts.reshape(len(obs) * k, -1)),
                        dtype=np.float64).reshape(len(obs), k)
    same = np.all(alts == acts[:, None, :], axis=-1)  # padding where a state has no alternative
    above = (g_expert[:, None] > g_alts) | same
    return {
        "expert_ranked_first": float(np.mean(np.all(above, axis=1))),
        "expert_above_alternative": float(np.mean(above[~same])) if (~same).any() else float("nan"),
        "n_alternatives": int(k),
        "g_expert": g_expert, "g_alternatives": g_alts, "alternatives": alts,
    }


def _generator_transitions(trainer: Any, env: Any, n_steps: int, seed: int) -> tuple[np.ndarray, ...]:
    """``n_steps`` transitions of the trainer's stochastic policy in ``env`` (true states, joint actions, true next
    states, terminated flags), time-limit ends kept apart from terminations."""
    venv: VecEnv = as_vec_env(env)
    venv.seed(seed)
    obs = venv.reset()
    rows: list[tuple[np.ndarray, ...]] = []
    while sum(len(r[0]) for r in rows) < n_steps:
        acts, _ = trainer.predict(obs, deterministic=False)
        next_obs, _, dones, infos = venv.step(acts)
        real_next = np.array(next_obs, copy=True)
        terminated = np.zeros(len(dones), dtype=bool)
        for i, done in enumerate(dones):
            if done:
                real_next[i] = infos[i].get("terminal_observation", real_next[i])
                terminated[i] = not infos[i].get("TimeLimit.truncated", False)
        rows.append((trainer._true_states(obs), np.asarray(acts), trainer._true_states(real_next), terminated))
        obs = next_obs
    return tuple(np.concatenate(parts)[:n_steps] for parts in zip(*rows))


def discriminator_accuracy(trainer: Any, transitions: tuple[np.ndarray, ...], label: int) -> float:
    """The share of ``transitions`` (true states, joint actions, true next states, terminated) that the trainer's
    learned reward's classifier (``trainer.discriminator_logits``) labels ``label`` (1: expert, 0: generated)."""
    obs, acts, next_obs, terminated = transitions
    masks = trainer._generator_masks(obs, None)
    act_dtype = th.long if trainer.agent_layout.is_discrete else th.float32
    batch = [th.as_tensor(np.asarray(x), dtype=dtype, device=trainer.device)
             for x, dtype in ((obs, th.float32), (acts, act_dtype), (next_obs, th.float32), (terminated, th.float32))]
    with th.no_grad():
        trainer.reward_net.eval()
        logits = trainer.discriminator_logits(*batch, action_masks=masks)
        trainer.reward_net.train()
    return float(((logits > 0).float() == label).float().mean())


def reward_quality(
    trainer: Any,
    demos: JointDemos | None = None,
    env: Any = None,
    true_reward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    n_states: int = 2000,
    n_random: int = 10,
    gen_steps: int = 2048,
    seed: int = 0,
) -> dict[str, Any]:
    """How well the trainer's learned reward ``g(s, a)`` (``trainer.reward``) singles out the expert's actions.

    :param trainer: a trained DecAIRL (or a baseline with ``reward``, ``reward_net`` and ``discriminator_logits``)
    :param demos: demonstrations to check on (default: the trainer's own)
    :param env: the env to collect ``gen_steps`` of the learner's own transitions in, for the discriminator's
        accuracy on generated rows (``None``: not measured)
    :param true_reward: ``(global obs [B, d], joint actions [B, k]) -> rewards [B]``, the task's reward where the
        user has one (``None``: no correlation)
    :param n_states: demonstration states checked (a uniform draw without replacement; all where there are fewer)
    :param n_random: uniformly random alternatives per state for Box agents
    :param gen_steps: generator transitions collected in ``env``
    :param seed: seeds the draws of states and alternatives and the env
    :return: ``expert_ranked_first``, the share of states where ``g`` of the expert's action is above that of every
        alternative; ``expert_above_alternative``, the share of (state, alternative) pairs it is above;
        ``disc_acc_expert`` (and ``disc_acc_gen`` with ``env``), the accuracy of the learned reward's own
        classifier ``sigmoid(f - log pi)`` (DecAIRL's separate reward net by default, the discriminator's otherwise);
        ``spearman_true_reward`` (with ``true_reward``);
        ``n_states``, ``n_alternatives``
    :raises ValueError: for demonstrations of another agent layout, or none at all
    """
    demos = trainer.demos if demos is None else demos
    if demos is None or len(demos) == 0:
        raise ValueError("reward_quality needs demonstrations: pass demos= or use a trainer that has them")
    if demos.obs.shape[1] != trainer.agent_layout.global_obs_dim:
        raise ValueError(f"demos have global states of width {demos.obs.shape[1]}; the trainer's layout has "
                         f"{trainer.agent_layout.global_obs_dim}")
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(len(demos), size=min(n_states, len(demos)), replace=False))
    obs, acts = demos.obs[idx], demos.acts[idx]
    masks = trainer._masks_of_demos(demos)
    masks = None if masks is None else masks[idx]
    ranking = expert_ranking(trainer.reward, trainer.agent_layout, obs, acts, masks, n_random, rng)
    g_expert, g_alts, alts = ranking.pop("g_expert"), ranking.pop("g_alternatives"), ranking.pop("alternatives")
    k = alts.shape[1]
    result: dict[str, Any] = {**ranking, "n_states": int(len(obs))}
    expert_rows = (demos.obs[idx], demos.acts[idx], demos.next_obs[idx], demos.terminals[idx])
    result["disc_acc_expert"] = discriminator_accuracy(trainer, expert_rows, 1)
    if env is not None:
        result["disc_acc_gen"] = discriminator_accuracy(trainer, _generator_transitions(trainer, env, gen_steps, seed), 0)
    if true_reward is not None:
        all_obs = np.concatenate([obs, np.repeat(obs, k, axis=0)])
        all_acts = np.concatenate([acts, alts.reshape(len(obs) * k, -1)])
        true = np.asarray(true_reward(all_obs, all_acts), dtype=np.float64).reshape(-1)
        result["spearman_true_reward"] = float(spearmanr(np.concatenate([g_expert, g_alts.reshape(-1)]), true)[0])
    return result
