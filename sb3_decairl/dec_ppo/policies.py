"""Decentralized actors and a centralized critic for Dec-PPO (CTDE).

:class:`DecActorCriticPolicy` is an SB3 ``ActorCriticPolicy`` whose action distribution is the product of
one distribution per agent. Each agent's actor is an MLP on that agent's slice of the flat global
observation (``actor_obs="local"``) or on the whole global state (``actor_obs="global"``); the critic is one
MLP on the global state. :class:`LocalPolicy` is one agent's actor alone, for deployment.

When all agents have equal local observation widths and equal Discrete action spaces (e.g. onion sorting) the
actors run as one batched pass (``group_actors``): their weights are stacked in :class:`GroupedLinear` layers
(agent k's weights are slice k, and slice k of the stacked input is agent k's own observation) and one masked
categorical over logits ``[B, n_agents, n]`` gives all agents' log-probs and entropies at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    Distribution,
    StateDependentNoiseDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor, create_mlp
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_decairl.common import compat
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.persistence.classes import register_model_class
from sb3_decairl.dec_ppo.distributions import GroupedMaskedCategorical, MaskedCategoricalDistribution, joint_masks_tensor
from sb3_decairl.dec_ppo.local_policy import LocalPolicy

ACTOR_OBS_CHOICES = ("local", "global")
MaybeMasks = th.Tensor | np.ndarray | None


def _split_arch(net_arch: list[int] | dict[str, list[int]] | None) -> tuple[list[int], list[int]]:
    """``net_arch`` in SB3 format -> (actor hidden sizes, critic hidden sizes)."""
    if net_arch is None:
        return [64, 64], [64, 64]
    if isinstance(net_arch, dict):
        unknown = set(net_arch) - {"pi", "vf"}
        if unknown:
            raise ValueError(f"net_arch dict may only have the keys 'pi' and 'vf', got {sorted(net_arch)}")
        return list(net_arch.get("pi", [])), list(net_arch.get("vf", []))
    if isinstance(net_arch, (list, tuple)) and all(isinstance(n, (int, np.integer)) for n in net_arch):
        return [int(n) for n in net_arch], [int(n) for n in net_arch]
    raise TypeError(f"net_arch must be a list of ints or dict(pi=[...], vf=[...]), got {net_arch!r}")


def _same_action_space(a: spaces.Space, b: spaces.Space) -> bool:
    if isinstance(a, spaces.Discrete) and isinstance(b, spaces.Discrete):
        return int(a.n) == int(b.n)
    if isinstance(a, spaces.Box) and isinstance(b, spaces.Box):
        return a.shape == b.shape and np.array_equal(a.low, b.low) and np.array_equal(a.high, b.high)
    return False


def _split_masks(action_masks: MaybeMasks, action_dims: Sequence[int], device: th.device) -> list[th.Tensor | None]:
    """Joint mask ``[..., sum_i n_i]`` (sb3-contrib format) -> one boolean mask ``[B, n_i]`` per agent."""
    masks = joint_masks_tensor(action_masks, action_dims, device)
    if masks is None:
        return [None] * len(action_dims)
    return list(th.split(masks, list(action_dims), dim=1))


class GroupedLinear(nn.Module):
    """``n`` independent linear layers applied in one batched matmul.

    ``weight`` is ``[n, in, out]`` and ``bias`` ``[n, 1, out]``; the input is ``[n, B, in]`` (slice ``k`` goes
    through layer ``k`` only) and the output ``[n, B, out]``.
    """

    def __init__(self, n: int, in_features: int, out_features: int) -> None:
        super().__init__()
        self.n, self.in_features, self.out_features = int(n), int(in_features), int(out_features)
        self.weight = nn.Parameter(th.empty(self.n, self.in_features, self.out_features))
        self.bias = nn.Parameter(th.zeros(self.n, 1, self.out_features))

    @classmethod
    def from_linears(cls, linears: Sequence[nn.Linear]) -> GroupedLinear:
        """Stack equally shaped ``nn.Linear`` layers (their current weights) into one grouped layer."""
        first = linears[0]
        layer = cls(len(linears), first.in_features, first.out_features).to(first.weight.device)
        with th.no_grad():
            layer.weight.copy_(th.stack([lin.weight.detach().t() for lin in linears]))
            layer.bias.copy_(th.stack([lin.bias.detach().unsqueeze(0) for lin in linears]))
        return layer

    def linear(self, k: int) -> nn.Linear:
        """Layer ``k`` as a plain ``nn.Linear`` (a copy)."""
        lin = nn.Linear(self.in_features, self.out_features)
        with th.no_grad():
            lin.weight.copy_(self.weight[k].t())
            lin.bias.copy_(self.bias[k, 0])
        return lin

    def forward(self, x: th.Tensor) -> th.Tensor:
        return th.baddbmm(self.bias, x, self.weight)

    def extra_repr(self) -> str:
        return f"n={self.n}, in_features={self.in_features}, out_features={self.out_features}"


def _group_sequential(nets: Sequence[nn.Sequential]) -> nn.Sequential:
    """Equally built MLPs (``Linear``/activation stacks) -> one MLP of :class:`GroupedLinear` layers."""
    layers: list[nn.Module] = []
    for modules in zip(*[list(net) for net in nets]):
        if isinstance(modules[0], nn.Linear):
            layers.append(GroupedLinear.from_linears(modules))  # type: ignore[arg-type]
        else:
            layers.append(modules[0])
    return nn.Sequential(*layers)


def _ungroup_sequential(net: nn.Sequential, k: int) -> nn.Sequential:
    """Member ``k`` of a grouped MLP as a plain ``nn.Sequential`` (same layout as ``create_mlp``)."""
    return nn.Sequential(*[m.linear(k) if isinstance(m, GroupedLinear) else m for m in net])


class DecMlpExtractor(nn.Module):
    """The hidden layers of the actors (one MLP per actor group) and of the centralized critic.

    With grouped actors the policy replaces ``actor_nets`` by one MLP of :class:`GroupedLinear` layers.

    :param actor_input_dims: input width of each actor group's MLP
    :param critic_input_dim: width of the global state
    :param pi_arch: hidden sizes of every actor
    :param vf_arch: hidden sizes of the critic
    :param activation_fn: activation after each hidden layer
    """

    def __init__(
        self,
        actor_input_dims: Sequence[int],
        critic_input_dim: int,
        pi_arch: list[int],
        vf_arch: list[int],
        activation_fn: type[nn.Module],
    ) -> None:
        super().__init__()
        self.actor_nets = nn.ModuleList(
            [nn.Sequential(*create_mlp(int(d), -1, pi_arch, activation_fn)) for d in actor_input_dims]
        )
        self.value_net = nn.Sequential(*create_mlp(int(critic_input_dim), -1, vf_arch, activation_fn))
        self.latent_dims_pi = [pi_arch[-1] if pi_arch else int(d) for d in actor_input_dims]
        self.latent_dim_vf = vf_arch[-1] if vf_arch else int(critic_input_dim)

    def forward_actor(self, features: th.Tensor, group: int) -> th.Tensor:
        """Latent code of actor group ``group``."""
        return self.actor_nets[group](features)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        """Latent code of the critic."""
        return self.value_net(features)


@register_model_class
class DecActorCriticPolicy(ActorCriticPolicy):
    """Decentralized actors, centralized critic: the policy of Dec-PPO.

    Accepts every keyword argument of SB3's ``ActorCriticPolicy`` and in addition:

    :param observation_space: the global observation space (a flat ``Box``)
    :param action_space: the joint action space (``MultiDiscrete`` or ``Box``)
    :param lr_schedule: learning rate schedule
    :param agent_layout: how the global observation and joint action split into agents (required; DecPPO
        takes it from the env when it is not in ``policy_kwargs``)
    :param actor_obs: ``"local"`` (each actor sees only its agent's slice, Dec-AIRL) or ``"global"`` (each
        actor sees the whole global state: the MMDP ablation)
    :param share_parameters: agents with equal spaces share one actor, whose input gets the agent's one-hot
        id within its group appended
    :param net_arch: SB3 format; ``pi`` applies to each actor, ``vf`` to the critic. Default 64x64 each.
    :param group_actors: compute all actors in one batched pass (stacked weights, one categorical over
        ``[B, n_agents, n]``). Only possible for two or more Discrete agents with equal local observation widths
        and equal action counts, ``actor_obs="local"`` and no parameter sharing. ``None`` (default): whenever
        possible. Each agent still has its own weights and sees only its own slice; the results equal the
        per-agent path's up to floating-point rounding.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        ortho_init: bool = True,
        use_sde: bool = False,
        log_std_init: float = 0.0,
        full_std: bool = True,
        use_expln: bool = False,
        squash_output: bool = False,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        share_features_extractor: bool = True,
        normalize_images: bool = False,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        agent_layout: AgentLayout | dict[str, Any] | None = None,
        actor_obs: str = "local",
        share_parameters: bool = False,
        group_actors: bool | None = None,
    ) -> None:
        if agent_layout is None:
            raise ValueError(
                "DecActorCriticPolicy needs an agent_layout: pass policy_kwargs=dict(agent_layout=...) or use an env "
                "with an `agent_layout` attribute (e.g. sb3_decairl.common.joint_env.JointEnv)"
            )
        if isinstance(agent_layout, dict):
            agent_layout = AgentLayout.from_dict(agent_layout)
        if not isinstance(agent_layout, AgentLayout):
            raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
        if actor_obs not in ACTOR_OBS_CHOICES:
            raise ValueError(f"actor_obs must be one of {ACTOR_OBS_CHOICES}, got {actor_obs!r}")
        if features_extractor_class is not FlattenExtractor:
            raise ValueError(
                "DecActorCriticPolicy slices the flat global observation per agent, so it needs "
                f"features_extractor_class=FlattenExtractor, got {features_extractor_class.__name__}"
            )
        _check_spaces(agent_layout, observation_space, action_space)
        if use_sde and agent_layout.is_discrete:
            raise ValueError("use_sde=True needs Box agents; the agents of this layout are Discrete")
        self._layout = agent_layout
        self.actor_obs = actor_obs
        self.share_parameters = bool(share_parameters)
        can_group = _can_group(agent_layout, actor_obs, self.share_parameters)
        if group_actors and not can_group:
            raise ValueError(
                "group_actors=True needs two or more Discrete agents with equal local observation widths and action "
                "counts, actor_obs='local' and share_parameters=False"
            )
        self.group_actors = can_group if group_actors is None else bool(group_actors)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            ortho_init=ortho_init,
            use_sde=use_sde,
            log_std_init=log_std_init,
            full_std=full_std,
            use_expln=use_expln,
            squash_output=squash_output,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            share_features_extractor=share_features_extractor,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
        )

    # ------------------------------------------------------------------ construction
    @property
    def agent_layout(self) -> AgentLayout:
        """The :class:`AgentLayout` the policy was built from."""
        return self._layout

    #: values per state the critic gives: 1, the centralized team value (subclasses may give one per agent)
    value_dim: int = 1

    @property
    def n_agents(self) -> int:
        """Number of agents."""
        return self._layout.n_agents

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                agent_layout=self._layout,
                actor_obs=self.actor_obs,
                share_parameters=self.share_parameters,
                group_actors=self.group_actors,
                normalize_images=self.normalize_images,
                share_features_extractor=self.share_features_extractor,
            )
        )
        return data

    def _make_groups(self) -> None:
        """Assign each agent to an actor group (its own, or one shared with agents of equal spaces)."""
        agent_layout = self._layout
        self.agent_groups: list[int] = []
        self.agent_group_positions: list[int] = []
        group_members: list[list[int]] = []
        for i in range(agent_layout.n_agents):
            found = None
            if self.share_parameters:
                for g, members in enumerate(group_members):
                    j = members[0]
                    same_obs = self.actor_obs == "global" or agent_layout.obs_dims[i] == agent_layout.obs_dims[j]
                    if same_obs and _same_action_space(agent_layout.action_spaces[i], agent_layout.action_spaces[j]):
                        found = g
                        break
            if found is None:
                group_members.append([i])
                found = len(group_members) - 1
            else:
                group_members[found].append(i)
            self.agent_groups.append(found)
            self.agent_group_positions.append(len(group_members[found]) - 1)
        self.group_members = group_members
        self.group_sizes = [len(m) for m in group_members]

    def _agent_input_dim(self, agent: int) -> int:
        base = self._layout.global_obs_dim if self.actor_obs == "global" else self._layout.obs_dims[agent]
        size = self.group_sizes[self.agent_groups[agent]]
        return base + (size if size > 1 else 0)

    def _make_agent_dist(self, agent: int) -> Distribution:
        space = self._layout.action_spaces[agent]
        if isinstance(space, spaces.Discrete):
            return MaskedCategoricalDistribution(int(space.n))
        dim = int(space.shape[0])
        if self.use_sde:
            return StateDependentNoiseDistribution(dim, **(self.dist_kwargs or {}))
        return DiagGaussianDistribution(dim)

    def _build(self, lr_schedule: Schedule) -> None:
        """Create the actors, the critic and the optimizer (creation and init order as SB3's ``_build``)."""
        self._make_groups()
        pi_arch, vf_arch = _split_arch(self.net_arch)
        group_input_dims = [self._agent_input_dim(members[0]) for members in self.group_members]
        self.mlp_extractor = DecMlpExtractor(
            group_input_dims, self._layout.global_obs_dim, pi_arch, vf_arch, self.activation_fn
        ).to(self.device)
        self.agent_dists: list[Distribution] = [self._make_agent_dist(i) for i in range(self.n_agents)]

        action_nets: list[nn.Module] = []
        log_stds: list[nn.Parameter] = []
        for g, members in enumerate(self.group_members):
            dist = self.agent_dists[members[0]]
            latent_dim = self.mlp_extractor.latent_dims_pi[g]
            if isinstance(dist, MaskedCategoricalDistribution):
                action_nets.append(dist.proba_distribution_net(latent_dim=latent_dim))
            elif isinstance(dist, StateDependentNoiseDistribution):
                net, log_std = dist.proba_distribution_net(
                    latent_dim=latent_dim, latent_sde_dim=latent_dim, log_std_init=self.log_std_init
                )
                action_nets.append(net)
                log_stds.append(log_std)
                for other in members[1:]:
                    self.agent_dists[other].sample_weights(log_std)  # type: ignore[union-attr]
            else:
                net, log_std = dist.proba_distribution_net(latent_dim=latent_dim, log_std_init=self.log_std_init)  # type: ignore[call-arg]
                action_nets.append(net)
                log_stds.append(log_std)
        self.action_nets = nn.ModuleList(action_nets)
        self.log_stds = nn.ParameterList(log_stds)
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)

        if self.ortho_init:
            module_gains = {
                self.features_extractor: np.sqrt(2),
                self.mlp_extractor: np.sqrt(2),
                self.action_nets: 0.01,
                self.value_net: 1,
            }
            for module, gain in module_gains.items():
                module.apply(partial(self.init_weights, gain=gain))

        if self.group_actors:
            # Built and initialized per agent exactly as above (same RNG draws), then stacked: agent k's weights
            # are slice k of every GroupedLinear.
            self.mlp_extractor.actor_nets = nn.ModuleList([_group_sequential(list(self.mlp_extractor.actor_nets))])
            self.action_nets = nn.ModuleList([GroupedLinear.from_linears(list(self.action_nets))])  # type: ignore[arg-type]

        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    # ------------------------------------------------------------------ per-agent pieces
    def _features(self, obs: PyTorchObs) -> th.Tensor:
        """Preprocessed flat global observation ``[B, global_obs_dim]``."""
        features = super(ActorCriticPolicy, self).extract_features(obs, self.pi_features_extractor)
        self._layout.check_obs(features, "obs")
        return features  # type: ignore[return-value]

    def agent_input(self, features: th.Tensor, agent: int) -> th.Tensor:
        """The input of agent ``agent``'s actor: its local slice (or the global state), plus its id one-hot when shared."""
        x = features if self.actor_obs == "global" else features[..., self._layout.obs_slices[agent]]
        size = self.group_sizes[self.agent_groups[agent]]
        if size > 1:
            one_hot = th.zeros((*x.shape[:-1], size), dtype=x.dtype, device=x.device)
            one_hot[..., self.agent_group_positions[agent]] = 1.0
            x = th.cat([x, one_hot], dim=-1)
        return x

    def _agent_distribution(self, features: th.Tensor, agent: int, mask: th.Tensor | None) -> Distribution:
        group = self.agent_groups[agent]
        latent = self.mlp_extractor.forward_actor(self.agent_input(features, agent), group)
        params = self.action_nets[group](latent)
        dist = self.agent_dists[agent]
        if isinstance(dist, MaskedCategoricalDistribution):
            if mask is not None and bool(mask.all()):
                mask = None
            return dist.proba_distribution(action_logits=params, masks=mask)
        log_std = self.log_stds[group]
        if isinstance(dist, StateDependentNoiseDistribution):
            return dist.proba_distribution(params, log_std, latent)
        return dist.proba_distribution(params, log_std)  # type: ignore[union-attr]

    def _distributions_from_features(self, features: th.Tensor, action_masks: MaybeMasks) -> list[Distribution]:
        masks = (
            _split_masks(action_masks, self._layout.action_dims, features.device)
            if self._layout.is_discrete
            else [None] * self.n_agents
        )
        if self.group_actors:
            logits = self._grouped_logits(features)
            out = []
            for i in range(self.n_agents):
                mask = masks[i]
                if mask is not None and bool(mask.all()):
                    mask = None
                out.append(self.agent_dists[i].proba_distribution(action_logits=logits[:, i], masks=mask))  # type: ignore[call-arg]
            return out
        return [self._agent_distribution(features, i, masks[i]) for i in range(self.n_agents)]

    # ------------------------------------------------------------------ grouped actors (one batched pass)
    def _grouped_logits(self, features: th.Tensor) -> th.Tensor:
        """Logits ``[B, n_agents, n]`` of all actors at once: agent k's slice of the input is its own local obs."""
        n = self.n_agents
        x = features.reshape(-1, n, self._layout.obs_dims[0]).transpose(0, 1)  # [n_agents, B, d], slices in order
        latent = self.mlp_extractor.actor_nets[0](x)
        return self.action_nets[0](latent).transpose(0, 1)  # [B, n_agents, n]

    def _grouped_distribution(self, features: th.Tensor, action_masks: MaybeMasks) -> GroupedMaskedCategorical:
        """All agents' (masked) categoricals over ``[B, n_agents, n]`` from one batched actor pass."""
        masks = joint_masks_tensor(action_masks, self._layout.action_dims, features.device)
        return GroupedMaskedCategorical(self._grouped_logits(features), masks)

    def agent_distributions(self, obs: PyTorchObs, action_masks: MaybeMasks = None) -> list[Distribution]:
        """One SB3 ``Distribution`` per agent (in layout order) for the global observations ``obs``.

        The returned objects are the policy's own distribution objects, updated in place: use them before
        the next call.

        :param obs: global observations ``[B, global_obs_dim]``
        :param action_masks: optional joint masks ``[B, sum_i n_i]`` (Discrete agents only)
        """
        return self._distributions_from_features(self._features(obs), action_masks)

    def _split_actions(self, actions: th.Tensor) -> list[th.Tensor]:
        actions = actions.reshape(-1, self._layout.joint_action_dim)
        parts = self._layout.split_actions(actions)
        if self._layout.is_discrete:
            return [p.long() for p in parts]
        return list(parts)

    def _join_actions(self, parts: list[th.Tensor]) -> th.Tensor:
        if self._layout.is_discrete:
            return th.stack([p.reshape(-1).long() for p in parts], dim=1)
        return th.cat([p.reshape(p.shape[0], -1) for p in parts], dim=1)

    # ------------------------------------------------------------------ SB3 interface
    def forward_per_agent(
        self, obs: th.Tensor, deterministic: bool = False, action_masks: MaybeMasks = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Sample joint actions; return ``(joint_actions, values [B, 1], log_probs [B, n_agents])``."""
        features = self._features(obs)
        values = self.value_net(self.mlp_extractor.forward_critic(features))
        if self.group_actors:
            grouped = self._grouped_distribution(features, action_masks)
            actions = grouped.get_actions(deterministic)
            return actions, values, grouped.log_prob(actions)
        parts, log_probs = [], []
        for dist in self._distributions_from_features(features, action_masks):
            action = dist.get_actions(deterministic=deterministic)
            parts.append(action)
            log_probs.append(dist.log_prob(action))
        return self._join_actions(parts), values, th.stack(log_probs, dim=1)

    def forward(  # type: ignore[override]
        self, obs: th.Tensor, deterministic: bool = False, action_masks: MaybeMasks = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Sample joint actions; return ``(joint_actions, values [B, 1], joint_log_prob [B])``."""
        actions, values, log_probs = self.forward_per_agent(obs, deterministic, action_masks)
        return actions, values, log_probs.sum(dim=1)

    def evaluate_actions_per_agent(
        self, obs: PyTorchObs, actions: th.Tensor, action_masks: MaybeMasks = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        """Values ``[B, 1]``, per-agent log-probs ``[B, n_agents]`` and entropies ``[B, n_agents]``.

        Entropies are ``None`` when a distribution has no analytical entropy (gSDE with ``squash_output``).
        """
        features = self._features(obs)
        values = self.value_net(self.mlp_extractor.forward_critic(features))
        if self.group_actors:
            grouped = self._grouped_distribution(features, action_masks)
            return values, grouped.log_prob(actions), grouped.entropy()
        log_probs, entropies = [], []
        for dist, action in zip(self._distributions_from_features(features, action_masks), self._split_actions(actions)):
            log_probs.append(dist.log_prob(action))
            entropies.append(dist.entropy())
        entropy = None if any(e is None for e in entropies) else th.stack(entropies, dim=1)  # type: ignore[arg-type]
        return values, th.stack(log_probs, dim=1), entropy

    def evaluate_actions(  # type: ignore[override]
        self, obs: PyTorchObs, actions: th.Tensor, action_masks: MaybeMasks = None
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        """SB3 contract: values ``[B, 1]``, joint log-prob ``[B]`` and joint entropy ``[B]`` (sums over agents)."""
        values, log_probs, entropies = self.evaluate_actions_per_agent(obs, actions, action_masks)
        return values, log_probs.sum(dim=1), None if entropies is None else entropies.sum(dim=1)

    def get_distribution(self, obs: PyTorchObs) -> Distribution:
        """Not available: the joint distribution is a product; use :meth:`agent_distributions`."""
        raise NotImplementedError(
            "DecActorCriticPolicy has one distribution per agent; use agent_distributions(obs, action_masks)"
        )

    def predict_values(self, obs: PyTorchObs) -> th.Tensor:
        """Centralized critic's values ``[B, 1]`` of global observations."""
        return self.value_net(self.mlp_extractor.forward_critic(self._features(obs)))

    def _predict(  # type: ignore[override]
        self, observation: PyTorchObs, deterministic: bool = False, action_masks: MaybeMasks = None
    ) -> th.Tensor:
        if self.group_actors:
            return self._grouped_distribution(self._features(observation), action_masks).get_actions(deterministic)
        dists = self.agent_distributions(observation, action_masks)
        return self._join_actions([d.get_actions(deterministic=deterministic) for d in dists])

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's ``predict`` (batched or single global observations) with optional joint ``action_masks``.

        This is sb3-contrib's ``MaskableActorCriticPolicy.predict`` (SB3's ``predict`` passing the masks to
        ``_predict``), called on this policy rather than copied: it uses only ``BasePolicy`` methods.

        :return: joint actions (int64 ``[B, n_agents]`` for Discrete agents, float32 ``[B, joint_dim]`` clipped or
            unsquashed to the bounds for Box agents) and ``state`` unchanged
        """
        return MaskableActorCriticPolicy.predict(self, observation, state, episode_start, deterministic, action_masks)  # type: ignore[arg-type]

    def reset_noise(self, n_envs: int = 1) -> None:
        """Sample new gSDE exploration matrices for every agent.

        :param n_envs: number of parallel envs (one matrix each)
        """
        if not self.use_sde:
            raise ValueError("reset_noise() is only available when using gSDE (use_sde=True)")
        for agent, dist in enumerate(self.agent_dists):
            dist.sample_weights(self.log_stds[self.agent_groups[agent]], batch_size=n_envs)  # type: ignore[union-attr]

    @classmethod
    def load(cls, path: str, device: th.device | str = "auto") -> DecActorCriticPolicy:  # type: ignore[override]
        """SB3's ``BasePolicy.load`` (a file written by ``policy.save``), on both supported SB3 stacks."""
        if compat.POLICY_LOAD_NEEDS_WEIGHTS_ONLY_FALSE:
            return compat.sb3_policy_load(cls, path, device)
        return super().load(path, device=device)

    def load_state_dict(self, state_dict: Any, strict: bool = True, assign: bool = False) -> Any:  # type: ignore[override]
        """``nn.Module.load_state_dict``; grouped actors also accept per-agent weights (``actor_nets.<agent>.*``)."""
        if self.group_actors:
            state_dict = _stack_per_agent_weights(state_dict, self.n_agents)
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    def agent_std(self, agent: str | int) -> th.Tensor:
        """Standard deviation parameters of a Box agent (``exp(log_std)``, or gSDE's ``get_std``)."""
        i = self._layout.index(agent)
        if self._layout.is_discrete:
            raise ValueError("Discrete agents have no std")
        log_std = self.log_stds[self.agent_groups[i]]
        dist = self.agent_dists[i]
        if isinstance(dist, StateDependentNoiseDistribution):
            return dist.get_std(log_std)
        return th.exp(log_std)

    def local_policy(self, agent: str | int) -> LocalPolicy:
        """A standalone copy of one agent's actor (see :class:`LocalPolicy`)."""
        i = self._layout.index(agent)
        group = self.agent_groups[i]
        space = self._layout.action_spaces[i]
        config: dict[str, Any] = {
            "agent": self._layout.agents[i],
            "input_dim": self._agent_input_dim(i) - (self.group_sizes[group] if self.group_sizes[group] > 1 else 0),
            "actor_obs": self.actor_obs,
            "agent_id": [self.agent_group_positions[i], self.group_sizes[group]] if self.group_sizes[group] > 1 else None,
            "pi_arch": _split_arch(self.net_arch)[0],
            "activation_fn": self.activation_fn.__name__,
            "action_space": (
                {"n": int(space.n)}
                if isinstance(space, spaces.Discrete)
                else {"low": space.low.astype(float).tolist(), "high": space.high.astype(float).tolist()}
            ),
            "use_sde": bool(self.use_sde),
            "dist_kwargs": dict(self.dist_kwargs or {}),
        }
        local = LocalPolicy(config)
        if self.group_actors:
            latent_net: nn.Module = _ungroup_sequential(self.mlp_extractor.actor_nets[0], i)
            action_net: nn.Module = self.action_nets[0].linear(i)  # type: ignore[operator]
        else:
            latent_net, action_net = self.mlp_extractor.actor_nets[group], self.action_nets[group]
        state = {f"latent_net.{k}": v for k, v in latent_net.state_dict().items()}
        state.update({f"action_net.{k}": v for k, v in action_net.state_dict().items()})
        if not self._layout.is_discrete:
            state["log_std"] = self.log_stds[group].detach()
        local.load_state_dict({k: v.detach().clone().cpu() for k, v in state.items()})
        return local


def _can_group(agent_layout: AgentLayout, actor_obs: str, share_parameters: bool) -> bool:
    """Whether all actors can run as one grouped pass (see ``group_actors``)."""
    return (
        agent_layout.n_agents > 1
        and agent_layout.is_discrete
        and actor_obs == "local"
        and not share_parameters
        and len(set(agent_layout.obs_dims)) == 1
        and all(_same_action_space(space, agent_layout.action_spaces[0]) for space in agent_layout.action_spaces)
    )


def has_per_agent_actor_weights(state_dict: Any) -> bool:
    """Whether a policy state dict holds per-agent actor weights (a policy saved with ``group_actors=False``)."""
    return any(k.startswith(("mlp_extractor.actor_nets.1.", "action_nets.1.")) for k in state_dict)


def _stack_per_agent_weights(state_dict: Any, n_agents: int) -> Any:
    """Per-agent ``nn.Linear`` actor weights -> the stacked ``GroupedLinear`` layout (other entries unchanged)."""
    if not has_per_agent_actor_weights(state_dict):
        return state_dict
    out = {}
    for key, value in state_dict.items():
        for prefix in ("mlp_extractor.actor_nets.", "action_nets."):
            if key.startswith(prefix):
                agent, _, rest = key[len(prefix):].partition(".")
                if agent == "0":
                    values = [state_dict[f"{prefix}{k}.{rest}"] for k in range(n_agents)]
                    stacked = (
                        th.stack([v.t() for v in values]) if rest.endswith("weight") else th.stack([v.unsqueeze(0) for v in values])
                    )
                    out[f"{prefix}0.{rest}"] = stacked
                break
        else:
            out[key] = value
    return out


def _check_spaces(agent_layout: AgentLayout, observation_space: spaces.Space, action_space: spaces.Space) -> None:
    if not isinstance(observation_space, spaces.Box) or observation_space.shape != (agent_layout.global_obs_dim,):
        raise ValueError(
            f"observation space must be a flat Box of shape ({agent_layout.global_obs_dim},) for {agent_layout}, got {observation_space}"
        )
    if agent_layout.is_discrete:
        ok = isinstance(action_space, spaces.MultiDiscrete) and list(action_space.nvec) == agent_layout.action_dims
        expected = f"MultiDiscrete({agent_layout.action_dims})"
    else:
        ok = isinstance(action_space, spaces.Box) and action_space.shape == (agent_layout.joint_action_dim,)
        expected = f"Box of shape ({agent_layout.joint_action_dim},)"
    if not ok:
        raise ValueError(f"joint action space must be {expected} for {agent_layout}, got {action_space}")
