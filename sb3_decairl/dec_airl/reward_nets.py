"""Reward networks of the AIRL discriminator, in the style of ``imitation.rewards.reward_nets``.

``StateActionRewardNet`` is the learned common reward ``g(s, a)`` on the raw global state and the
joint action (discrete actions one-hot per agent). ``ShapedRewardNet`` adds a learned potential:
``f(s, a, s', d) = g(s, a) + gamma (1 - d) h(s') - h(s)``; the discriminator's logit is
``f - log pi(a | s)``. Both normalize their observation inputs with their own running statistics, so
they take raw observations even when the policy trains under ``VecNormalize``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from torch import nn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute

#: Hidden sizes of ``g`` and ``h`` by default: the paper's onion-sorting size (it used 256x2 for feeding, as
#: ``zoo_configs/dec_airl.yml`` does). One default for :class:`StateActionRewardNet`, :func:`build_reward_net`
#: and :class:`~sb3_decairl.DecAIRL`.
DEFAULT_REWARD_HID_SIZES: tuple[int, ...] = (128, 128)

_ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "elu": nn.ELU,
    "leaky_relu": nn.LeakyReLU,
    "silu": nn.SiLU,
}


def resolve_activation(activation: str | type[nn.Module]) -> type[nn.Module]:
    """An activation class from a class or one of the names in ``_ACTIVATIONS``."""
    if isinstance(activation, str):
        if activation.lower() not in _ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; choose one of {sorted(_ACTIVATIONS)} or pass an nn.Module class")
        return _ACTIVATIONS[activation.lower()]
    if isinstance(activation, type) and issubclass(activation, nn.Module):
        return activation
    raise TypeError(f"activation must be a name or an nn.Module class, got {activation!r}")


def activation_name(activation: type[nn.Module]) -> str:
    """The name under which ``activation`` is known to :func:`resolve_activation` (for saving)."""
    for name, cls in _ACTIVATIONS.items():
        if cls is activation:
            return name
    raise ValueError(f"activation {activation.__name__} cannot be saved by name; use one of {sorted(_ACTIVATIONS)}")


def build_mlp(in_size: int, hid_sizes: Sequence[int], activation: type[nn.Module]) -> nn.Sequential:
    """An MLP ``in_size -> hid_sizes... -> 1``."""
    layers: list[nn.Module] = []
    size = in_size
    for hidden in hid_sizes:
        layers += [nn.Linear(size, int(hidden)), activation()]
        size = int(hidden)
    layers.append(nn.Linear(size, 1))
    return nn.Sequential(*layers)


class RunningNorm(nn.Module):
    """Normalize inputs by a running mean and variance, updated from each batch seen in training mode.

    As ``imitation.util.networks.RunningNorm``, statistics are buffers (saved in the state dict). The
    owner decides which inputs update them (:meth:`update_stats`), so that, for example, the next
    states of a batch are not counted twice.

    :param num_features: input width
    :param eps: added to the variance
    """

    def __init__(self, num_features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.register_buffer("running_mean", th.zeros(num_features))
        self.register_buffer("running_var", th.ones(num_features))
        self.register_buffer("count", th.tensor(0.0))

    def update_stats(self, batch: th.Tensor) -> None:
        """Merge the mean and variance of ``batch`` into the running statistics (parallel algorithm)."""
        batch = batch.detach().reshape(-1, batch.shape[-1])
        n = batch.shape[0]
        if n == 0:
            return
        batch_mean = batch.mean(0)
        batch_var = batch.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.running_mean
        self.running_mean += delta * n / total
        m_a = self.running_var * self.count
        m_b = batch_var * n
        self.running_var = (m_a + m_b + delta**2 * self.count * n / total) / total
        self.count += n

    def forward(self, x: th.Tensor) -> th.Tensor:
        return (x - self.running_mean) / th.sqrt(self.running_var + self.eps)


class StateActionRewardNet(nn.Module):
    """The learned common reward ``g(s, a)``: an MLP on the global state and the joint action.

    :param agent_layout: the agent layout (global obs width, action kinds)
    :param hid_sizes: hidden layer sizes
    :param activation: activation class or name (``"relu"``, ``"tanh"``, ...)
    :param normalize_input: normalize the global state with running statistics
    """

    layout = renamed_attribute("layout", "agent_layout")

    def __init__(
        self,
        agent_layout: AgentLayout,
        hid_sizes: Sequence[int] = DEFAULT_REWARD_HID_SIZES,
        activation: str | type[nn.Module] = nn.ReLU,
        normalize_input: bool = True,
    ) -> None:
        super().__init__()
        self.agent_layout = agent_layout
        self.hid_sizes = tuple(int(h) for h in hid_sizes)
        self.activation = resolve_activation(activation)
        self.normalize_input = normalize_input
        self.obs_norm: nn.Module = RunningNorm(agent_layout.global_obs_dim) if normalize_input else nn.Identity()
        self.mlp = build_mlp(agent_layout.global_obs_dim + agent_layout.one_hot_action_dim, self.hid_sizes, self.activation)

    def forward(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """``g(s, a)`` of shape ``[batch]`` from raw global obs ``[batch, obs_dim]`` and joint actions."""
        self.agent_layout.check_obs(obs, "obs")
        self.agent_layout.check_actions(acts, "acts")
        obs = obs.float()
        if self.training and isinstance(self.obs_norm, RunningNorm):
            self.obs_norm.update_stats(obs)
        x = th.cat([self.obs_norm(obs), self.agent_layout.one_hot_actions(acts)], dim=-1)
        return self.mlp(x).squeeze(-1)


class PotentialNet(nn.Module):
    """The shaping potential ``h(s)`` on the global state.

    :param obs_dim: global obs width
    :param hid_sizes: hidden layer sizes
    :param activation: activation class
    :param normalize_input: normalize inputs with running statistics
    """

    def __init__(
        self, obs_dim: int, hid_sizes: Sequence[int], activation: type[nn.Module], normalize_input: bool = True
    ) -> None:
        super().__init__()
        self.obs_norm: nn.Module = RunningNorm(obs_dim) if normalize_input else nn.Identity()
        self.mlp = build_mlp(obs_dim, hid_sizes, activation)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return self.mlp(self.obs_norm(obs.float())).squeeze(-1)

    def update_stats(self, obs: th.Tensor) -> None:
        """Update the input statistics with a batch of states (no-op without normalization)."""
        if isinstance(self.obs_norm, RunningNorm):
            self.obs_norm.update_stats(obs.float())


class ShapedRewardNet(nn.Module):
    """``f(s, a, s', d) = g(s, a) + gamma (1 - d) h(s') - h(s)``, the AIRL discriminator's reward.

    :param base: the state-action reward ``g``
    :param gamma: discount factor of the shaping term (the generator's ``gamma``)
    :param potential_hid_sizes: hidden sizes of ``h`` (default: those of ``g``)
    :param activation: activation of ``h`` (default: that of ``g``)
    """

    def __init__(
        self,
        base: StateActionRewardNet,
        gamma: float = 0.99,
        potential_hid_sizes: Sequence[int] | None = None,
        activation: str | type[nn.Module] | None = None,
    ) -> None:
        super().__init__()
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
        self.base = base
        self.gamma = float(gamma)
        self.potential_hid_sizes = tuple(potential_hid_sizes if potential_hid_sizes is not None else base.hid_sizes)
        act = resolve_activation(activation) if activation is not None else base.activation
        self.potential = PotentialNet(base.agent_layout.global_obs_dim, self.potential_hid_sizes, act, base.normalize_input)

    @property
    def agent_layout(self) -> AgentLayout:
        """The agent layout of the base net."""
        return self.base.agent_layout

    layout = renamed_attribute("layout", "agent_layout")

    def forward(self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor, terminated: th.Tensor) -> th.Tensor:
        """``f`` of shape ``[batch]``; ``terminated`` flags (not time-limit ends) zero the next state's potential."""
        return self.forward_parts(obs, acts, next_obs, terminated)[0]

    def forward_parts(
        self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor, terminated: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """``(f, g)``: the shaped reward and the state-action reward it is built on, from one pass of each net."""
        g = self.base(obs, acts)
        return g + self.shaping(obs, next_obs, terminated), g

    def shaping(self, obs: th.Tensor, next_obs: th.Tensor, terminated: th.Tensor) -> th.Tensor:
        """The potential-based term ``gamma (1 - d) h(s') - h(s)`` of ``f`` (``h`` of both states in one pass)."""
        if self.training:
            self.potential.update_stats(obs)
        h = self.potential(th.cat([obs, next_obs]))
        h_obs, h_next = h[: obs.shape[0]], h[obs.shape[0] :]
        return self.gamma * (1.0 - terminated.float()) * h_next - h_obs

    def config(self) -> dict[str, Any]:
        """Constructor arguments (JSON-compatible) to rebuild this net with :func:`build_reward_net`."""
        return {
            "hid_sizes": list(self.base.hid_sizes),
            "potential_hid_sizes": list(self.potential_hid_sizes),
            "activation": activation_name(self.base.activation),
            "normalize_input": self.base.normalize_input,
            "gamma": self.gamma,
        }


def build_reward_net(
    agent_layout: AgentLayout,
    hid_sizes: Sequence[int] = DEFAULT_REWARD_HID_SIZES,
    potential_hid_sizes: Sequence[int] | None = None,
    activation: str | type[nn.Module] = "relu",
    normalize_input: bool = True,
    gamma: float = 0.99,
) -> ShapedRewardNet:
    """A :class:`ShapedRewardNet` around a new :class:`StateActionRewardNet`."""
    base = StateActionRewardNet(agent_layout, hid_sizes=hid_sizes, activation=activation, normalize_input=normalize_input)
    return ShapedRewardNet(base, gamma=gamma, potential_hid_sizes=potential_hid_sizes)
