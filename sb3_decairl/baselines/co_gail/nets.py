"""Co-GAIL's networks and losses: the recognition net q(z | s, a_human), the code consistency loss, the GAIL
discriminator with its gradient penalty, and the running normalizer of the generator's returns."""


from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from torch import nn

from sb3_decairl.baselines.latent import DEFAULT_CODE_SIZE
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.dec_airl.reward_nets import StateActionRewardNet, activation_name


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


def gradient_penalty(
    logit_fn: Callable[[th.Tensor], th.Tensor],
    expert_inputs: th.Tensor,
    gen_inputs: th.Tensor,
    alpha: th.Tensor,
    lam: float = 10.0,
) -> th.Tensor:
    """WGAN-style penalty ``lam * mean((||grad_x D(x_mix)||_2 - 1)^2)`` at ``x_mix = alpha x_E + (1 - alpha) x_G``.

    As the official ``compute_grad_pen``, on the discriminator's input vectors (state and action concatenated;
    discrete actions one-hot, so their interpolates lie between one-hot vectors).

    :param logit_fn: the discriminator on input vectors ``[B, d] -> [B]``
    :param expert_inputs: expert input vectors ``[B, d]``
    :param gen_inputs: generator input vectors ``[B, d]``
    :param alpha: mixing weights ``[B]`` or ``[B, 1]`` in ``[0, 1]``
    :param lam: the penalty weight lambda
    """
    alpha = alpha.reshape(-1, 1).to(expert_inputs)
    mix = (alpha * expert_inputs.detach() + (1.0 - alpha) * gen_inputs.detach()).requires_grad_(True)
    out = logit_fn(mix)
    (grad,) = th.autograd.grad(out.sum(), mix, create_graph=True)
    return lam * (th.linalg.vector_norm(grad, dim=1) - 1.0).pow(2).mean()


class GAILDiscriminator(nn.Module):
    """``D(s, a) = sigmoid(logit(s, a))`` on the raw global state and the joint action.

    The logit net is a :class:`~sb3_decairl.dec_airl.reward_nets.StateActionRewardNet` (discrete actions one-hot per
    agent, its own running input normalization of ``s``).

    :param agent_layout: the raw agent layout (no ``z``)
    :param hid_sizes: hidden sizes (the official 2x64)
    :param activation: activation (the official Tanh)
    :param normalize_input: normalize ``s`` with running statistics
    """

    def __init__(
        self,
        agent_layout: AgentLayout,
        hid_sizes: Sequence[int] = (64, 64),
        activation: str | type[nn.Module] = "tanh",
        normalize_input: bool = True,
    ) -> None:
        super().__init__()
        self.net = StateActionRewardNet(agent_layout, hid_sizes=hid_sizes, activation=activation, normalize_input=normalize_input)

    @property
    def agent_layout(self) -> AgentLayout:
        """The raw agent layout."""
        return self.net.agent_layout

    layout = renamed_attribute("layout", "agent_layout")

    def forward(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """The logit ``log D - log(1 - D)`` ``[B]`` (in training mode the input statistics are updated)."""
        return self.net(obs, acts)

    def input_vectors(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """The logit MLP's inputs: normalized state and joint action (one-hot per discrete agent)."""
        return th.cat([self.net.obs_norm(obs.float()), self.agent_layout.one_hot_actions(acts)], dim=-1)

    def logits_from_inputs(self, inputs: th.Tensor) -> th.Tensor:
        """The logit of input vectors (see :meth:`input_vectors`)."""
        return self.net.mlp(inputs).squeeze(-1)

    def config(self) -> dict[str, Any]:
        """Constructor arguments (JSON-compatible)."""
        return {
            "hid_sizes": list(self.net.hid_sizes),
            "activation": activation_name(self.net.activation),
            "normalize_input": self.net.normalize_input,
        }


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
