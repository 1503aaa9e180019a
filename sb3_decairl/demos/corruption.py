"""Label noise for experiments: corrupt a fraction of demonstrated states and actions (recogniser errors)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from sb3_decairl.demos import JointDemos


def corrupt_demos(
    demos: JointDemos,
    state_frac: float = 0.0,
    action_frac: float = 0.0,
    seed: int | None = None,
    onehot_blocks: Mapping[str, Sequence[int]] | None = None,
    state_noise_std: float = 0.1,
    action_noise_std: float = 0.1,
    return_indices: bool = False,
) -> JointDemos | tuple[JointDemos, np.ndarray, np.ndarray]:
    """Relabel a fraction of the state labels and of the action labels at random (recogniser errors).

    ``round(state_frac * N)`` distinct rows get a corrupted state and, independently,
    ``round(action_frac * N)`` distinct rows a corrupted action; each corrupted row changes one
    agent, drawn uniformly.

    - State: if the agent has ``onehot_blocks`` (sizes of the categorical one-hot blocks that make
      up its local observation, summing to its size), one block with at least two categories is
      drawn and set to a different category, drawn uniformly. Otherwise Gaussian noise of std
      ``state_noise_std`` is added to the agent's local observation, clipped to its observation
      bounds. The same state appears as ``next_obs`` of the previous row of its episode; that copy is
      changed too, so the sequence stays consistent.
    - Action: Discrete, a different valid action drawn uniformly (agents with a single action are
      never drawn); Box, Gaussian noise of std ``action_noise_std`` clipped to the bounds.

    :param state_frac: fraction of rows with a corrupted state, in [0, 1]
    :param action_frac: fraction of rows with a corrupted action, in [0, 1]
    :param seed: the same seed gives the same corruption
    :param onehot_blocks: ``{agent: [block sizes]}`` for one-hot encoded local observations
    :param state_noise_std: std of the state noise for agents without one-hot blocks
    :param action_noise_std: std of the action noise for Box agents
    :param return_indices: also return the corrupted state rows and action rows
    :return: new demonstrations (and, with ``return_indices``, the two sorted row index arrays)
    """
    for name, frac in (("state_frac", state_frac), ("action_frac", action_frac)):
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {frac}")
    agent_layout = demos.agent_layout
    blocks = dict(onehot_blocks or {})
    for agent, sizes in blocks.items():
        i = agent_layout.index(agent)
        if sum(sizes) != agent_layout.obs_dims[i] or any(int(s) < 1 for s in sizes):
            raise ValueError(
                f"onehot_blocks[{agent!r}] = {list(sizes)} must be positive sizes summing to the agent's "
                f"observation size {agent_layout.obs_dims[i]}"
            )
    rng = np.random.default_rng(seed)
    n = len(demos)
    obs, next_obs, acts = demos.obs.copy(), demos.next_obs.copy(), demos.acts.copy()
    state_rows = np.sort(rng.choice(n, size=int(round(state_frac * n)), replace=False))
    for row in state_rows:
        agent_i = int(rng.integers(agent_layout.n_agents))
        agent = agent_layout.agents[agent_i]
        sl = agent_layout.obs_slices[agent_i]
        local = obs[row, sl].copy()
        sizes = [int(s) for s in blocks.get(agent, [])]
        multi = [b for b, s in enumerate(sizes) if s > 1]
        if multi:
            b = multi[int(rng.integers(len(multi)))]
            start = sum(sizes[:b])
            current = int(np.argmax(local[start : start + sizes[b]]))
            others = [c for c in range(sizes[b]) if c != current]
            local[start : start + sizes[b]] = 0.0
            local[start + others[int(rng.integers(len(others)))]] = 1.0
        else:
            space = agent_layout.obs_spaces[agent_i]
            local = np.clip(local + rng.normal(0.0, state_noise_std, size=local.shape), space.low, space.high)
        original = obs[row].copy()
        obs[row, sl] = local
        if row > 0 and demos.episode_index[row - 1] == demos.episode_index[row] and np.array_equal(next_obs[row - 1], original):
            next_obs[row - 1] = obs[row]
    discrete_agents = [i for i, d in enumerate(agent_layout.action_dims) if not agent_layout.is_discrete or d > 1]
    n_act = int(round(action_frac * n))
    if n_act and not discrete_agents:
        raise ValueError("action corruption needs an agent with at least two Discrete actions")
    action_rows = np.sort(rng.choice(n, size=n_act, replace=False))
    for row in action_rows:
        agent_i = discrete_agents[int(rng.integers(len(discrete_agents)))]
        if agent_layout.is_discrete:
            current = int(acts[row, agent_i])
            others = [a for a in range(agent_layout.action_dims[agent_i]) if a != current]
            acts[row, agent_i] = others[int(rng.integers(len(others)))]
        else:
            sl = agent_layout.action_slices[agent_i]
            space = agent_layout.action_spaces[agent_i]
            noisy = acts[row, sl] + rng.normal(0.0, action_noise_std, size=acts[row, sl].shape)
            acts[row, sl] = np.clip(noisy, space.low, space.high)
    out = type(demos)(
        obs, acts, next_obs, demos.dones.copy(), demos.episode_index.copy(), agent_layout,
        rewards=None if demos.rewards is None else demos.rewards.copy(),
        truncated=demos.truncated.copy(),
    )
    if return_indices:
        return out, state_rows, action_rows
    return out
