"""The AIRL math of Dec-AIRL and its baselines (docs/design.md, 3.1 and 4.4): the generator's reward from the shaped
reward ``f`` and ``log pi``, one discriminator step, and the learned reward ``g(s, a)`` with its input checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.validation import check_finite, field_array

#: the generator's rewards: ``f - log pi`` (paper eq. 2), ``-log(1 - D)`` (the authors' code), ``f`` (imitation's)
GEN_REWARDS = ("airl", "softplus", "shaped")


def airl_generator_reward(kind: str, f: th.Tensor, log_pi: th.Tensor) -> th.Tensor:
    """The AIRL generator's reward (one of ``GEN_REWARDS``): ``"airl"`` = ``f - log pi`` = ``log D - log(1 - D)``,
    ``"softplus"`` = ``-log(1 - D)``, ``"shaped"`` = ``f``."""
    logits = f - log_pi
    if kind == "airl":
        return logits
    if kind == "softplus":
        return F.softplus(logits)
    return f


def reward_net_inputs(
    agent_layout: AgentLayout,
    device: th.device | str,
    obs: np.ndarray,
    acts: np.ndarray,
    next_obs: np.ndarray,
    terminated: np.ndarray,
) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
    """A batch of transitions as the reward nets take it: float states and terminated flags, and the joint actions as
    integers for Discrete agents (one-hot inside the net) or floats for Box agents.

    :param agent_layout: the agent layout (Discrete or Box agents)
    :param device: torch device of the tensors
    """
    act_dtype = th.long if agent_layout.is_discrete else th.float32
    return (
        th.as_tensor(np.asarray(obs), dtype=th.float32, device=device),
        th.as_tensor(np.asarray(acts), dtype=act_dtype, device=device),
        th.as_tensor(np.asarray(next_obs), dtype=th.float32, device=device),
        th.as_tensor(np.asarray(terminated), dtype=th.float32, device=device),
    )


def mixture_log_density(log_pi: th.Tensor, log_u: th.Tensor, share: float) -> th.Tensor:
    """``log((1 - share) pi + share u)`` from ``log pi`` and ``log u`` (the density of drawing from ``pi`` but, with
    probability ``share``, from ``u``), computed without leaving log space.

    :param share: in ``[0, 1)``; ``0`` returns ``log_pi``
    """
    if share == 0.0:
        return log_pi
    return th.logaddexp(log_pi + math.log1p(-share), log_u + math.log(share))


def airl_discriminator_step(
    reward_net: nn.Module,
    optimizer: th.optim.Optimizer,
    expert: Sequence[th.Tensor],
    expert_log_pi: th.Tensor,
    gen: Sequence[th.Tensor],
    gen_log_pi: th.Tensor,
) -> dict[str, float]:
    """One AIRL discriminator step: binary cross-entropy on the logits ``f - log pi``, expert rows labelled 1,
    generator rows 0 (with per-agent discriminators, ``[B, n_agents]`` logits, every column alike).

    :param reward_net: ``f(s, a, s', terminated)``
    :param optimizer: the reward net's optimizer
    :param expert: expert ``(obs, acts, next_obs, terminated)`` tensors
    :param expert_log_pi: the generator policy's ``log pi`` of the expert rows
    :param gen: generator ``(obs, acts, next_obs, terminated)`` tensors
    :param gen_log_pi: the behaviour policy's ``log pi`` of the generator rows
    :return: loss and accuracies (overall, on expert rows, on generator rows)
    """
    n = expert[0].shape[0]
    batch = [th.cat([e, x]) for e, x in zip(expert, gen)]
    logits = reward_net(*batch) - th.cat([expert_log_pi, gen_log_pi])
    labels = th.cat([th.ones(n, device=logits.device), th.zeros(gen[0].shape[0], device=logits.device)])
    labels = labels.reshape(-1, *([1] * (logits.dim() - 1))).expand_as(logits)  # one column per discriminator
    loss = F.binary_cross_entropy_with_logits(logits, labels)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    with th.no_grad():
        correct = (logits > 0).float() == labels
        return {
            "loss": float(loss),
            "acc": float(correct.float().mean()),
            "acc_expert": float(correct[:n].float().mean()),
            "acc_gen": float(correct[n:].float().mean()),
        }


def check_state_actions(agent_layout: AgentLayout, obs: Any, acts: Any) -> tuple[np.ndarray, np.ndarray]:
    """Global observations and joint actions as arrays, checked against ``agent_layout`` (a ``ValueError`` naming ``obs``
    or ``acts``): shapes ``[B, global_obs_dim]`` / ``[B, joint_action_dim]`` (or one of each), finite numbers,
    integers in each agent's range for Discrete agents (a float such as ``1.7`` or a bool is refused, not truncated).
    """
    obs_arr = field_array("obs", obs, "float")
    acts_arr = field_array("acts", acts, "int" if agent_layout.is_discrete else "float")
    if obs_arr.ndim not in (1, 2) or obs_arr.shape[-1:] != (agent_layout.global_obs_dim,):
        raise ValueError(
            f"obs must have shape [B, {agent_layout.global_obs_dim}] or [{agent_layout.global_obs_dim}] (global state of agents "
            f"{agent_layout.agents}), got {obs_arr.shape}"
        )
    expected_acts = obs_arr.shape[:-1] + (agent_layout.joint_action_dim,)
    if acts_arr.shape != expected_acts:
        raise ValueError(
            f"acts must have shape {list(expected_acts)} (one joint action of agents {agent_layout.agents} per "
            f"observation), got {acts_arr.shape}"
        )
    check_finite("obs", obs_arr)
    check_finite("acts", acts_arr)
    if agent_layout.is_discrete:
        flat = acts_arr.reshape(-1, agent_layout.n_agents)
        bad = (flat < 0) | (flat >= np.asarray(agent_layout.action_dims))
        if bad.any():
            row, agent = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(
                f"acts of agent {agent_layout.agents[agent]!r} must lie in [0, {agent_layout.action_dims[agent]}), got "
                f"{int(flat[row, agent])} in row {row}"
            )
    return obs_arr, acts_arr


def learned_reward(reward_net: nn.Module, agent_layout: AgentLayout, device: th.device, obs: Any, acts: Any) -> np.ndarray:
    """``g(s, a)`` of a shaped reward net (its ``base``) for raw global observations and joint actions, checked
    with :func:`check_state_actions` (``[B]``, or a scalar for one state)."""
    obs_arr, acts_arr = check_state_actions(agent_layout, obs, acts)
    obs_t = th.as_tensor(obs_arr, dtype=th.float32, device=device)
    acts_t = th.as_tensor(acts_arr, dtype=th.long if agent_layout.is_discrete else th.float32, device=device)
    single = obs_t.dim() == 1
    if single:
        obs_t, acts_t = obs_t[None], acts_t[None]
    reward_net.eval()
    with th.no_grad():
        g = reward_net.base(obs_t, acts_t).cpu().numpy()
    reward_net.train()
    return g[0] if single else g
