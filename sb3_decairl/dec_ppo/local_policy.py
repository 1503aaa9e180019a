"""One agent's actor alone, for decentralized execution: predict, save/load without SB3, ONNX export."""

from __future__ import annotations

import io
import json
import os
import zipfile
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    Distribution,
    StateDependentNoiseDistribution,
)
from stable_baselines3.common.torch_layers import create_mlp
from torch import nn

from sb3_decairl.common.env_checks import mask_error
from sb3_decairl.common.files import atomic_write
from sb3_decairl.persistence.archive import model_load_path, open_model_archive, read_json_member, read_tensor_member, tensors_do_not_fit, write_model_file
from sb3_decairl.persistence.schema import check_model_config
from sb3_decairl.persistence.tensors import check_model_tensors
from sb3_decairl.dec_ppo.distributions import MaskedCategoricalDistribution, apply_action_mask

MaybeMasks = th.Tensor | np.ndarray | None
_FORMAT = "sb3_decairl.LocalPolicy/2"
_CONFIG_MEMBER = "local_policy.json"
_WEIGHTS_MEMBER = "state_dict.pth"


class LocalPolicy(nn.Module):
    """One agent's actor alone: its MLP, action head and distribution, for decentralized execution.

    Build it with ``DecActorCriticPolicy.local_policy(agent)`` or ``DecPPO.agent_policy(name)``. Its input is the
    agent's local observation ``[B, d_i]``, or the global state when the policy was trained with
    ``actor_obs="global"`` (``input_is_global`` is then True). An agent-id one-hot of a shared actor is appended
    internally.

    A policy trained under ``VecNormalize`` carries the agent's slice of the observation statistics (see
    :meth:`set_obs_normalization`; ``DecPPO.agent_policy`` sets them), so it reads **raw** observations and acts
    exactly as the joint policy did on the normalized ones; the statistics travel in :meth:`save` and in the
    ONNX graph.

    :param config: JSON-compatible description (see ``local_policy``)
    """

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        self.config = json.loads(json.dumps(config))
        with th.random.fork_rng(devices=[]):
            self._build_from_config()

    def _build_from_config(self) -> None:
        from sb3_decairl.persistence.classes import ACTIVATION_CLASSES

        # only the activations the package writes (a config is data: it must not pick any torch module)
        allowed = {cls.__name__: cls for cls in ACTIVATION_CLASSES}
        activation = allowed.get(self.config["activation_fn"]) if isinstance(self.config["activation_fn"], str) else None
        if activation is None:
            raise ValueError(f"activation_fn {self.config['activation_fn']!r} is not one of {sorted(allowed)}")
        agent_id = self.config["agent_id"]
        net_input = int(self.config["input_dim"]) + (int(agent_id[1]) if agent_id else 0)
        pi_arch = [int(n) for n in self.config["pi_arch"]]
        self.latent_net = nn.Sequential(*create_mlp(net_input, -1, pi_arch, activation))
        latent_dim = pi_arch[-1] if pi_arch else net_input
        space = self.config["action_space"]
        self.is_discrete = "n" in space
        if self.is_discrete:
            self.action_space: spaces.Space = spaces.Discrete(int(space["n"]))
            self.dist: Distribution = MaskedCategoricalDistribution(int(space["n"]))
            self.action_net = nn.Linear(latent_dim, int(space["n"]))
        else:
            low = np.asarray(space["low"], dtype=np.float32)
            high = np.asarray(space["high"], dtype=np.float32)
            self.action_space = spaces.Box(low=low, high=high, dtype=np.float32)
            dim = int(low.shape[0])
            if self.config["use_sde"]:
                self.dist = StateDependentNoiseDistribution(dim, **self.config["dist_kwargs"])
                self.action_net, log_std = self.dist.proba_distribution_net(latent_dim, latent_sde_dim=latent_dim)
            else:
                self.dist = DiagGaussianDistribution(dim)
                self.action_net, log_std = self.dist.proba_distribution_net(latent_dim)
            self.log_std = log_std
            self.register_buffer("low", th.as_tensor(low), persistent=False)
            self.register_buffer("high", th.as_tensor(high), persistent=False)
        norm = self.config.get("obs_norm")
        if norm is not None:
            width = int(self.config["input_dim"])
            self.register_buffer("obs_mean", th.zeros(width, dtype=th.float32))
            self.register_buffer("obs_var", th.ones(width, dtype=th.float32))

    @property
    def normalizes_obs(self) -> bool:
        """Whether raw observations are normalized inside the policy (trained under ``VecNormalize``)."""
        return self.config.get("obs_norm") is not None

    def set_obs_normalization(self, mean: np.ndarray, var: np.ndarray, clip_obs: float, epsilon: float = 1e-8) -> None:
        """Normalize raw observations inside the policy as ``VecNormalize`` does:
        ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``.

        :param mean: running mean of this policy's input (the agent's slice, or the whole state for global actors)
        :param var: running variance, same shape
        :param clip_obs: ``VecNormalize.clip_obs``
        :param epsilon: ``VecNormalize.epsilon``
        """
        mean = np.asarray(mean, dtype=np.float32).reshape(-1)
        var = np.asarray(var, dtype=np.float32).reshape(-1)
        if mean.shape != (self.obs_dim,) or var.shape != (self.obs_dim,):
            raise ValueError(
                f"mean and var must have shape ({self.obs_dim},) (this policy's input), got {mean.shape} and {var.shape}"
            )
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
            raise ValueError("mean must be finite and var finite and non-negative")
        if not float(clip_obs) > 0:
            raise ValueError(f"clip_obs must be positive, got {clip_obs}")
        device = next(self.parameters()).device
        self.config["obs_norm"] = {"clip_obs": float(clip_obs), "epsilon": float(epsilon)}
        if not hasattr(self, "obs_mean"):
            self.register_buffer("obs_mean", th.zeros(self.obs_dim, dtype=th.float32, device=device))
            self.register_buffer("obs_var", th.ones(self.obs_dim, dtype=th.float32, device=device))
        with th.no_grad():
            self.obs_mean.copy_(th.as_tensor(mean))
            self.obs_var.copy_(th.as_tensor(var))

    def normalize_obs(self, obs: th.Tensor) -> th.Tensor:
        """Raw observations as the actor saw them in training (identity without normalization)."""
        norm = self.config.get("obs_norm")
        if norm is None:
            return obs
        scaled = (obs - self.obs_mean) / th.sqrt(self.obs_var + norm["epsilon"])
        return th.clamp(scaled, -norm["clip_obs"], norm["clip_obs"])

    @property
    def agent(self) -> str:
        """The agent's name."""
        return str(self.config["agent"])

    @property
    def input_is_global(self) -> bool:
        """True when the actor was trained on the global state (``actor_obs="global"``)."""
        return self.config["actor_obs"] == "global"

    @property
    def squash_output(self) -> bool:
        return bool(self.config["use_sde"] and self.config["dist_kwargs"].get("squash_output", False))

    @property
    def obs_dim(self) -> int:
        """Width of the observation this policy reads."""
        return int(self.config["input_dim"])

    def _net_input(self, obs: th.Tensor) -> th.Tensor:
        if obs.shape[-1] != self.obs_dim:
            what = "global state" if self.input_is_global else f"local observation of agent {self.agent!r}"
            raise ValueError(f"the input must be the {what} with last dimension {self.obs_dim}, got {tuple(obs.shape)}")
        agent_id = self.config["agent_id"]
        if agent_id:
            one_hot = th.zeros((*obs.shape[:-1], int(agent_id[1])), dtype=obs.dtype, device=obs.device)
            one_hot[..., int(agent_id[0])] = 1.0
            obs = th.cat([obs, one_hot], dim=-1)
        return obs

    def distribution(self, obs: th.Tensor, action_mask: MaybeMasks = None) -> Distribution:
        """The agent's action distribution for (raw) observations ``[B, obs_dim]``."""
        latent = self.latent_net(self._net_input(self.normalize_obs(obs.float())))
        params = self.action_net(latent)
        if self.is_discrete:
            mask = None if action_mask is None else th.as_tensor(action_mask, device=params.device).reshape(params.shape)
            return self.dist.proba_distribution(action_logits=params, masks=mask)  # type: ignore[call-arg]
        if isinstance(self.dist, StateDependentNoiseDistribution):
            if not hasattr(self.dist, "exploration_mat"):
                self.dist.sample_weights(self.log_std)
            return self.dist.proba_distribution(params, self.log_std, latent)
        return self.dist.proba_distribution(params, self.log_std)  # type: ignore[union-attr]

    def reset_noise(self, batch_size: int = 1) -> None:
        """Sample a new gSDE exploration matrix (gSDE policies only)."""
        if not isinstance(self.dist, StateDependentNoiseDistribution):
            raise ValueError("reset_noise() is only available for gSDE policies")
        self.dist.sample_weights(self.log_std, batch_size=batch_size)

    def _postprocess(self, actions: th.Tensor) -> th.Tensor:
        if self.is_discrete:
            return actions.long()
        if self.squash_output:
            return self.low + 0.5 * (actions + 1.0) * (self.high - self.low)
        return th.max(th.min(actions, self.high), self.low)

    def forward(self, obs: th.Tensor, deterministic: bool = True, action_mask: MaybeMasks = None) -> th.Tensor:
        """Actions (clipped or unsquashed to the bounds for Box) for observations ``[B, obs_dim]``."""
        dist = self.distribution(obs, action_mask)
        return self._postprocess(dist.get_actions(deterministic=deterministic))

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_mask: np.ndarray | None = None,
    ) -> tuple[np.ndarray, None]:
        """SB3-style ``predict`` on the agent's own observation (batched ``[B, d]`` or single ``[d]``).

        :param action_mask: Discrete agents: the valid actions, bool ``[n]`` or ``[B, n]`` (at least one per row)
        :return: actions (int64 ``[B]`` / scalar for Discrete, float32 ``[B, a]`` / ``[a]`` for Box) and ``None``; an
            empty batch ``[0, d]`` gives no actions
        :raises ValueError: for an observation that is not ``[d]`` or ``[B, d]``, or a mask of the wrong shape, with
            NaN, or with no valid action in a row
        """
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            what = "global state" if self.input_is_global else f"local observation of agent {self.agent!r}"
            raise ValueError(f"the input must be the {what} with last dimension {self.obs_dim}, [{self.obs_dim}] or "
                             f"[B, {self.obs_dim}], got shape {obs.shape}")
        single = obs.ndim == 1
        batch = obs.reshape(-1, self.obs_dim)
        action_mask = self._checked_mask(action_mask, len(batch))
        if len(batch) == 0:
            shape = (0,) if self.is_discrete else (0, *self.action_space.shape)
            return np.zeros(shape, dtype=np.int64 if self.is_discrete else np.float32), None
        device = next(self.parameters()).device
        with th.no_grad():
            actions = self.forward(th.as_tensor(batch, device=device), deterministic, action_mask)
        out = actions.cpu().numpy()
        out = out.astype(np.int64) if self.is_discrete else out.astype(np.float32)
        return (out[0] if single else out), None

    def _checked_mask(self, action_mask: Any, rows: int) -> np.ndarray | None:
        """``action_mask`` as bool ``[rows, n]``, or ``None``; a ``ValueError`` for one predict cannot act under."""
        if action_mask is None:
            return None
        if not self.is_discrete:
            raise ValueError("action_mask is for Discrete agents; this agent's actions are a Box")
        n = int(self.action_space.n)  # type: ignore[attr-defined]
        mask = np.asarray(action_mask)
        if mask.dtype.kind not in "biuf" or mask.shape not in ((n,), (rows, n)) or (rows != 1 and mask.shape == (n,)):
            raise ValueError(f"action_mask must be bool [{n}] for one observation or [B, {n}] for B of them (this "
                             f"agent's {n} actions), got {mask.dtype} of shape {mask.shape}")
        entries = mask_error(mask, mask.size, "action_mask")  # the env checks' rule for a mask's entries
        if entries is not None:
            raise ValueError(f"action_mask must hold booleans (or 0 and 1); it holds other numbers or NaN ({entries})")
        mask = mask.astype(bool).reshape(rows, n)
        if rows and not mask.any(axis=1).all():
            raise ValueError(f"action_mask allows no action in row {int(np.flatnonzero(~mask.any(axis=1))[0])}")
        return mask

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the policy to one file, atomically (see :func:`~sb3_decairl.common.files.atomic_write`).

        The file is a zip of ``local_policy.json`` (the config: layout of the net, action space, observation
        normalization, as JSON) and ``state_dict.pth`` (the weights, plain tensors, read back with
        ``torch.load(weights_only=True)``); nothing in it is unpickled by :meth:`load`.

        :param path: the file to write (``.zip`` appended only when the name has no suffix, as SB3 does; its folder
            is created)
        """
        write_model_file(path, _CONFIG_MEMBER, {"format": _FORMAT, "config": self.config},
                         {_WEIGHTS_MEMBER: {k: v.detach().cpu() for k, v in self.state_dict().items()}})

    @classmethod
    def load(cls, path: str | os.PathLike[str], device: th.device | str = "cpu") -> LocalPolicy:
        """Read a file written by :meth:`save`, without unpickling anything.

        The config is read as JSON and the weights with ``torch.load(weights_only=True)``; files of the earlier
        format (one torch file of config and weights) are read with ``weights_only=True`` too. A member that is
        not what it should be (a pickle in place of the JSON, objects other than tensors in the weights) is
        refused with a ``ValueError`` naming the file and the member.

        :param path: a file written by :meth:`save`
        :param device: torch device of the loaded policy
        """
        name = str(model_load_path(path, "LocalPolicy"))
        try:
            with open_model_archive(name, "LocalPolicy file") as z:
                members = set(z.namelist())
                if _CONFIG_MEMBER not in members:
                    _refuse_other_zips(name, members)
                    return cls._load_single_torch_file(name, device)
                config = read_json_member(z, _CONFIG_MEMBER, name)
                state = read_tensor_member(z, _WEIGHTS_MEMBER, name)
        except zipfile.BadZipFile as error:
            raise ValueError(f"{name!r} is not a LocalPolicy file written by LocalPolicy.save: {error}") from error
        if not isinstance(config, dict) or config.get("format") != _FORMAT or not isinstance(config.get("config"), dict):
            raise ValueError(f"{name!r}: member {_CONFIG_MEMBER!r} is not a LocalPolicy config (format {_FORMAT!r})")
        policy = cls(config["config"])
        try:
            policy.load_state_dict(state)
        except RuntimeError as error:  # a tensor of another shape, a missing or extra key
            raise tensors_do_not_fit(name, (_WEIGHTS_MEMBER,), error) from error
        return policy.to(device)

    @classmethod
    def _load_single_torch_file(cls, path: str, device: th.device | str) -> LocalPolicy:
        """The earlier format: one torch file ``{"config", "state_dict"}``, read with ``weights_only=True``."""
        try:
            data = th.load(path, map_location="cpu", weights_only=True)
        except Exception as error:  # noqa: BLE001 - torch raises several types for foreign or unsafe content
            raise ValueError(
                f"{path!r} is not a LocalPolicy file, or holds objects other than tensors and plain containers "
                f"(refused, nothing was unpickled): {type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
            ) from error
        if not isinstance(data, dict) or "config" not in data or "state_dict" not in data:
            raise ValueError(f"{path!r} is not a LocalPolicy file (expected the keys 'config' and 'state_dict')")
        # the same config and tensors as the current format's members, checked by the same schema
        check_model_config({"format": _FORMAT, "config": data["config"]}, path, "config")
        check_model_tensors(data["state_dict"], path, "state_dict")
        policy = cls(data["config"])
        try:
            policy.load_state_dict(data["state_dict"])
        except RuntimeError as error:  # a tensor of another shape, a missing or extra key
            raise tensors_do_not_fit(path, ("state_dict",), error) from error
        return policy.to(device)

    def export_onnx(
        self, path: str | os.PathLike[str], opset_version: int = 17, with_action_mask: bool = False
    ) -> None:
        """Export the deterministic policy as ONNX: ``obs [B, obs_dim]`` -> ``action`` and ``logits`` / ``mean``.

        ``obs`` is the raw observation: the observation normalization, if set, is part of the graph.

        Discrete: outputs ``action`` (int64 ``[B]``, argmax of the masked logits) and ``logits`` ``[B, n]``; with
        ``with_action_mask`` the graph takes a second input ``action_mask`` (bool ``[B, n]``). Box: outputs
        ``action`` (float32 ``[B, a]``, clipped or unsquashed to the bounds) and ``mean`` ``[B, a]``.
        The graph is built in memory and written atomically (see :func:`~sb3_decairl.common.files.atomic_write`).

        :param path: the ``.onnx`` file to write (its folder must exist)
        :param opset_version: ONNX opset
        :param with_action_mask: add the ``action_mask`` input (Discrete agents)
        """
        require_onnx_exporter()
        module = _OnnxActor(self, with_action_mask).eval().cpu()
        dummy = th.zeros((1, self.obs_dim), dtype=th.float32)
        inputs: tuple[th.Tensor, ...] = (dummy,)
        names = ["obs"]
        if with_action_mask:
            if not self.is_discrete:
                raise ValueError("with_action_mask=True needs a Discrete agent")
            inputs = (dummy, th.ones((1, int(self.action_space.n)), dtype=th.bool))  # type: ignore[attr-defined]
            names.append("action_mask")
        outputs = ["action", "logits" if self.is_discrete else "mean"]
        graph = io.BytesIO()
        th.onnx.export(
            module,
            inputs,
            graph,
            input_names=names,
            output_names=outputs,
            dynamic_axes={n: {0: "batch"} for n in names + outputs},
            opset_version=opset_version,
            dynamo=False,
        )
        atomic_write(path, graph.getvalue())


def _refuse_other_zips(path: str, members: set[str]) -> None:
    """Refuse a zip without ``local_policy.json`` that is not a torch file either (torch's zips keep every record in
    one folder), naming what it looks like: a model file of another class, SB3's pickled zip, or another zip."""
    top_level = sorted(m for m in members if "/" not in m.rstrip("/"))
    if not top_level:
        return  # a torch file: the earlier format
    configs = [m for m in top_level if m.endswith(".json")]
    what = (f"the model file of another class (its settings are in {configs[0]!r}; load it with that class's load or "
            "load_trainer)" if configs else "SB3's pickled zip" if "data" in members else
            f"a zip of the members {top_level[:10]}")
    raise ValueError(f"{path!r} is not a LocalPolicy file (no {_CONFIG_MEMBER!r}): it is {what}")


def require_onnx_exporter() -> None:
    """Refuse, naming the packages, before an export when torch's ONNX exporter lacks ``onnx`` or ``onnxscript``
    (both come with the package's install; an environment that removed them gets this instead of torch's message)."""
    import importlib.util

    missing = [name for name in ("onnx", "onnxscript") if importlib.util.find_spec(name) is None]
    if missing:
        raise ImportError(f"ONNX export needs {' and '.join(missing)} (pip install {' '.join(missing)}; "
                          "`pip install sb3-decairl` installs them)")


class _OnnxActor(nn.Module):
    """Deterministic forward of a :class:`LocalPolicy`, traceable for ONNX."""

    def __init__(self, policy: LocalPolicy, with_action_mask: bool) -> None:
        super().__init__()
        self.policy = policy
        self.with_action_mask = with_action_mask

    def forward(self, obs: th.Tensor, action_mask: th.Tensor | None = None) -> tuple[th.Tensor, th.Tensor]:
        params = self.policy.action_net(self.policy.latent_net(self.policy._net_input(self.policy.normalize_obs(obs))))
        if self.policy.is_discrete:
            if action_mask is not None:
                params = apply_action_mask(params, action_mask)
            return th.argmax(params, dim=1), params
        action = th.tanh(params) if self.policy.squash_output else params
        return self.policy._postprocess(action), params
