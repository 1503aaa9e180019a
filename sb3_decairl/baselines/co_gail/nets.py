"""Co-GAIL's networks and losses: the recognition net q(z | s, a_human), the code consistency loss and the running
normalizer of the generator's returns. The GAIL discriminator and its gradient penalty, which decentralized GAIL shares,
are :mod:`sb3_decairl.baselines.gail`'s (imported here too, where they were before)."""


from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from torch import nn

from sb3_decairl.baselines.gail import GAILDiscriminator, gradient_penalty
from sb3_decairl.baselines.latent import DEFAULT_CODE_SIZE

__all__ = ["GAILDiscriminator", "RecognitionNet", "ReturnNormalizer", "code_consistency_loss", "gradient_penalty"]


class RecognitionNet(nn.Module):
    """``q(z | s, a_H)``: Linear(obs + human action -> 64), ReLU, Linear(64 -> code_size), Tanh.

    :param obs_dim: width of the raw global state ``s`` (without ``z``)
    :param action_space: the human's action space (``Discrete``: one-hot input; ``Box``: the action itself)
    :param code_size: width of ``z``
    :param hidden: hidden width
    """

    def __init__(self, obs_dim: int, action_space: spaces.Space, code_size: int = DEFAULT_CODE_SIZE, hidden: int = 64) -> None:
        super().__init__()
        self.is_discrete = isinstance(action_space, spaces.Discrete)
        self.action_dim = int(action_space.n) if self.is_discrete else int(action_space.shape[0])  # type: ignore[attr-defined]
        self.obs_dim = int(obs_dim)
        self.code_size = int(code_size)
        self.net = nn.Sequential(
            nn.Linear(self.obs_dim + self.action_dim, int(hidden)), nn.ReLU(), nn.Linear(int(hidden), self.code_size), nn.Tanh()
        )

    def action_features(self, human_actions: th.Tensor) -> th.Tensor:
        """The human's actions as input vectors: one-hot ``[B, n]`` (Discrete, from ``[B]``) or ``[B, k]`` (Box)."""
        if self.is_discrete:
            return F.one_hot(human_actions.reshape(-1).long(), num_classes=self.action_dim).float()
        return human_actions.reshape(-1, self.action_dim).float()

    def forward(self, obs: th.Tensor, human_actions: th.Tensor) -> th.Tensor:
        """``z_hat [B, code_size]`` from raw states ``[B, obs_dim]`` and the human's actions (see :meth:`action_features`)."""
        return self.forward_features(obs, self.action_features(human_actions))

    def forward_features(self, obs: th.Tensor, action_features: th.Tensor) -> th.Tensor:
        """``z_hat`` from raw states and action input vectors (e.g. a differentiable Gaussian mean)."""
        return self.net(th.cat([obs.float(), action_features], dim=-1))


def code_consistency_loss(predicted: th.Tensor, codes: th.Tensor, coef: float = 0.1) -> th.Tensor:
    """Co-GAIL's forward consistency ``coef * mean_rows ||q(s, a_H) - z||_2``.

    :param predicted: ``q(s, a_H)`` ``[B, code_size]``
    :param codes: the codes ``z`` the samples were collected with ``[B, code_size]``
    :param coef: weight (0.1 in the official code)
    """
    return coef * th.linalg.vector_norm(predicted - codes, dim=-1).mean()


class ReturnNormalizer:
    """The official reward scaling: rewards divided by ``sqrt(var(R) + eps)`` of the running discounted returns.

    One estimate for all envs (SB3's ``RunningMeanStd``, as the official code): per env, ``R <- gamma R + r`` after
    every step (``R = 0`` again after an episode end), the step's vector of ``R`` over envs is merged into the running
    statistics, and the step's rewards are divided by the square root of the variance so far.

    :param gamma: discount of the returns (the generator's)
    :param n_envs: number of envs
    :param epsilon: added to the variance
    """

    def __init__(self, gamma: float, n_envs: int, epsilon: float = 1e-8) -> None:
        self.gamma = float(gamma)
        self.epsilon = float(epsilon)
        self.rms = RunningMeanStd(shape=())
        self.returns = np.zeros(int(n_envs), dtype=np.float64)

    def __call__(self, rewards: np.ndarray, dones: np.ndarray) -> np.ndarray:
        """Scale one rollout of rewards, step-major ``[n_steps * n_envs]`` with its episode ends (updates the statistics)."""
        n_envs = self.returns.shape[0]
        r = np.asarray(rewards, dtype=np.float64).reshape(-1, n_envs)
        d = np.asarray(dones, dtype=bool).reshape(-1, n_envs)
        out = np.empty_like(r)
        for t in range(r.shape[0]):
            self.returns = self.returns * self.gamma + r[t]
            self.rms.update(self.returns)
            out[t] = r[t] / np.sqrt(self.rms.var + self.epsilon)
            self.returns[d[t]] = 0.0
        return out.reshape(-1).astype(np.float32)

    def state_dict(self) -> dict[str, th.Tensor]:
        """The statistics as tensors."""
        return {
            "mean": th.tensor(float(self.rms.mean), dtype=th.float64),
            "var": th.tensor(float(self.rms.var), dtype=th.float64),
            "count": th.tensor(float(self.rms.count), dtype=th.float64),
            "returns": th.as_tensor(self.returns.copy()),
        }

    def load_state_dict(self, state: dict[str, th.Tensor]) -> None:
        """Restore :meth:`state_dict` (the per-env returns only when the env count matches)."""
        self.rms.mean = np.float64(state["mean"].item())
        self.rms.var = np.float64(state["var"].item())
        self.rms.count = float(state["count"].item())
        returns = state["returns"].numpy().astype(np.float64)
        if returns.shape == self.returns.shape:
            self.returns = returns


# ---------------------------------------------------------------------- the generator
