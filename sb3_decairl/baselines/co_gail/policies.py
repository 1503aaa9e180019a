"""Co-GAIL's generator: the co-policy (actors on the global state and the code, with the recognition net), its PPO
with the two auxiliary losses, and the deployment agent that recovers the code from the human."""


from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import Schedule

from sb3_decairl.baselines.latent import LatentCodeLayout
from sb3_decairl.persistence.classes import register_model_class
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.buffers import DecRolloutBufferSamples
from sb3_decairl.dec_ppo.local_policy import LocalPolicy
from sb3_decairl.dec_ppo.policies import DecActorCriticPolicy

from sb3_decairl.baselines.co_gail.nets import RecognitionNet, code_consistency_loss


@register_model_class
class CoGAILPolicy(DecActorCriticPolicy):
    """DecActorCriticPolicy on ``(s, z)`` with actors on the global state and the recognition net ``q(z | s, a_H)``.

    The recognition net is a submodule, so the policy's one optimizer (and its gradient clipping) covers it, and it
    is saved with the policy. Accepts every argument of :class:`DecActorCriticPolicy` (``actor_obs`` must be
    ``"global"``) and:

    :param latent: the :class:`~sb3_decairl.baselines.latent.LatentCodeLayout` (or its ``to_dict()``) whose
        augmented layout is the policy's ``agent_layout``
    :param recognition_hidden: hidden width of the recognition net
    """

    def __init__(
        self,
        *args: Any,
        latent: LatentCodeLayout | dict[str, Any] | None = None,
        recognition_hidden: int = 64,
        actor_obs: str = "global",
        **kwargs: Any,
    ) -> None:
        if latent is None:
            raise ValueError("CoGAILPolicy needs latent= (a LatentCodeLayout); CoGAIL builds it from the env")
        self.latent = latent if isinstance(latent, LatentCodeLayout) else LatentCodeLayout.from_dict(latent)
        self.recognition_hidden = int(recognition_hidden)
        if actor_obs != "global":
            raise ValueError(f"Co-GAIL's actors read the global state: actor_obs must be 'global', got {actor_obs!r}")
        super().__init__(*args, actor_obs=actor_obs, **kwargs)
        if self.agent_layout != self.latent.augmented:
            raise ValueError(f"agent_layout {self.agent_layout} is not the augmented layout {self.latent.augmented}")

    def _build(self, lr_schedule: Schedule) -> None:
        latent = self.latent
        self.recognition = RecognitionNet(
            latent.raw.global_obs_dim, latent.raw.action_spaces[latent.agent_index], latent.code_size, self.recognition_hidden
        )
        super()._build(lr_schedule)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(latent=self.latent.to_dict(), recognition_hidden=self.recognition_hidden)
        return data

    @property
    def code_agent_index(self) -> int:
        """Index of the human (the agent whose action ``q`` reads)."""
        return self.latent.agent_index

    def recognize(self, raw_obs: th.Tensor, human_actions: th.Tensor) -> th.Tensor:
        """``z_hat = q(s, a_H)`` for raw states ``[B, d]`` and the human's actions."""
        return self.recognition(raw_obs, human_actions)


class CoGAILPPO(DecPPO):
    """DecPPO whose minibatch loss adds Co-GAIL's code and inverse losses (one optimizer over actors, critic and ``q``).

    Takes every DecPPO argument and:

    :param code_coef: weight of ``||q(s, a_H^pi) - z||_2`` on rollout samples (official 0.1); ``a_H^pi`` is the
        human's sampled action (Discrete) or the mode of its current distribution (Box, differentiable)
    :param inv_coef: weight of the inverse loss on expert batches (official 0.1): the human's negative log-likelihood
        of its expert action (Discrete, under the expert's masks) or ``||mean - a_H^exp||_2`` (Box), the human actor
        acting on ``(s, q(s, a_H^exp))``
    :param expert_batch_fn: ``n -> (raw obs [n, d], human actions, joint masks or None)`` expert rows for the inverse
        loss (set by :class:`CoGAIL`; not saved); without it the inverse loss is skipped
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"CoGAILPolicy": CoGAILPolicy}
    policy: CoGAILPolicy

    def __init__(
        self,
        policy: str | type[CoGAILPolicy],
        env: Any,
        *args: Any,
        code_coef: float = 0.1,
        inv_coef: float = 0.1,
        expert_batch_fn: Callable[[int], tuple[th.Tensor, th.Tensor, np.ndarray | None]] | None = None,
        **kwargs: Any,
    ) -> None:
        self.code_coef = float(code_coef)
        self.inv_coef = float(inv_coef)
        self.expert_batch_fn = expert_batch_fn
        super().__init__(policy, env, *args, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "expert_batch_fn"]

    def _minibatch_loss(
        self, batch: DecRolloutBufferSamples, clip_range: float, clip_range_vf: float | None
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        """DecPPO's loss plus ``code_loss`` (rollout samples) and ``inv_loss`` (an expert batch of the same size)."""
        loss, stats = super()._minibatch_loss(batch, clip_range, clip_range_vf)
        code_loss = self.code_loss(batch.observations, batch.actions)
        loss = loss + code_loss
        stats["code_loss"] = code_loss.detach()
        if self.expert_batch_fn is not None:
            inv_loss = self.inverse_loss(*self.expert_batch_fn(int(batch.observations.shape[0])))
            loss = loss + inv_loss
            stats["inv_loss"] = inv_loss.detach()
        return loss, stats

    def code_loss(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """``code_coef * ||q(s, a_H^pi) - z||_2`` on augmented observations and the joint actions taken."""
        policy = self.policy
        latent, h = policy.latent, policy.code_agent_index
        raw, codes = latent.strip_code(obs), latent.code_of(obs)
        if latent.raw.is_discrete:
            predicted = policy.recognize(raw, actions[:, h])
        else:
            mode = policy.agent_distributions(obs)[h].mode()
            predicted = policy.recognition.forward_features(raw, mode)
        return code_consistency_loss(predicted, codes, self.code_coef)

    def inverse_loss(self, raw_obs: th.Tensor, human_actions: th.Tensor, masks: np.ndarray | None = None) -> th.Tensor:
        """``inv_coef`` times the reconstruction error of the expert human action from ``pi_H(s, q(s, a_H^exp))``."""
        policy = self.policy
        latent, h = policy.latent, policy.code_agent_index
        codes = policy.recognize(raw_obs, human_actions)
        dist = policy.agent_distributions(latent.add_code(raw_obs, codes), masks)[h]
        if latent.raw.is_discrete:
            return -self.inv_coef * dist.log_prob(human_actions.reshape(-1).long()).mean()
        return self.inv_coef * th.linalg.vector_norm(dist.mode() - human_actions, dim=-1).mean()

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint actions on raw global states with ``z = 0`` (or ``state = (z [B, code_size],)``), or on augmented ones.

        Raw states are what SB3's and the package's callbacks (``EvalCallback``, ``LBACallback``) pass to
        ``model.predict``; augmented observations (``[s, z]``, as the training env returns them) are used as they are.
        ``state`` is returned unchanged; ``episode_start`` is not used.

        :param observation: raw global states ``[B, d]`` or ``[d]`` (or augmented ones)
        :param state: ``(z,)`` codes per row, or ``None``
        :param episode_start: unused
        :param deterministic: most likely actions
        :param action_masks: joint action masks ``[B, sum_i n_i]``
        """
        latent = self.policy.latent
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        if obs.shape[-1] != latent.augmented.global_obs_dim:
            latent.raw.check_obs(obs, "observation")
            codes = np.zeros((obs.shape[0], latent.code_size), dtype=np.float32)
            if state is not None:
                codes = np.asarray(state[0], dtype=np.float32).reshape(obs.shape[0], latent.code_size)
            obs = latent.add_code(obs, codes)
        actions, _ = super().predict(obs, deterministic=deterministic, action_masks=action_masks)
        return (actions[0] if single else actions), state

    def _log_training(self, history: list[dict[str, th.Tensor]], *args: Any) -> None:
        super()._log_training(history, *args)
        for key in ("code_loss", "inv_loss"):
            if history and key in history[0]:
                self.logger.record(f"train/{key}", float(th.stack([h[key] for h in history]).mean()))


# ---------------------------------------------------------------------- deployment
class CoGAILAgentPolicy:
    """One agent of a trained Co-GAIL team on the global state, with ``z`` recovered from the human.

    Co-GAIL's actors read the **global** state (and ``z``): this policy is not decentralized, which is the point of
    the baseline. The recurrent ``state`` is ``(z [B, code_size],)``: ``z = 0`` at an episode start (or without a
    state), then the estimate ``z_hat = q(s, a_H)`` of the last pair passed to :meth:`observe_human` (the official
    evaluation re-estimates it every step).

    :param local: the agent's actor alone (its input is the augmented global state)
    :param recognition: a copy of the recognition net
    :param latent: the code layout
    """

    def __init__(self, local: LocalPolicy, recognition: RecognitionNet, latent: LatentCodeLayout) -> None:
        self.local = local
        self.recognition = recognition.eval()
        self.latent = latent

    @property
    def agent(self) -> str:
        """The agent's name."""
        return self.local.agent

    def initial_state(self, n: int = 1) -> tuple[np.ndarray]:
        """``z = 0`` for ``n`` envs."""
        return (np.zeros((int(n), self.latent.code_size), dtype=np.float32),)

    def _codes(self, state: tuple[np.ndarray, ...] | None, n: int, episode_start: np.ndarray | None) -> np.ndarray:
        if state is None:
            return self.initial_state(n)[0]
        codes = np.array(state[0], dtype=np.float32).reshape(-1, self.latent.code_size)
        if codes.shape[0] != n:
            raise ValueError(f"state holds codes for {codes.shape[0]} envs, the observation batch has {n}")
        if episode_start is not None:
            codes[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        return codes

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_mask: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray]]:
        """The agent's action on the raw global state (SB3's ``predict``; batched ``[B, d]`` or single ``[d]``).

        :param observation: raw global state(s) (without ``z``)
        :param state: ``(z [B, code_size],)`` from the last call or :meth:`observe_human`; ``None``: ``z = 0``
        :param episode_start: rows starting an episode get ``z = 0``
        :param deterministic: the most likely action
        :param action_mask: the agent's own action mask ``[B, n]`` (Discrete agents)
        :return: the agent's actions (as :meth:`LocalPolicy.predict`) and the state ``(z,)``
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        codes = self._codes(state, obs.shape[0], episode_start)
        actions, _ = self.local.predict(self.latent.add_code(obs, codes), deterministic=deterministic, action_mask=action_mask)
        return (actions[0] if single else actions), (codes,)

    def observe_human(self, observation: np.ndarray, human_action: np.ndarray) -> tuple[np.ndarray]:
        """The state after seeing the human act: ``(z_hat = clip(q(s, a_H), -1, 1),)``.

        :param observation: raw global state(s) the human acted in, ``[B, d]`` or ``[d]``
        :param human_action: the human's action(s) (ints for Discrete, vectors for Box)
        """
        obs = th.as_tensor(np.asarray(observation, dtype=np.float32)).reshape(-1, self.latent.raw.global_obs_dim)
        acts = th.as_tensor(np.asarray(human_action))
        with th.no_grad():
            codes = self.recognition(obs, acts).clamp(-1.0, 1.0).numpy().astype(np.float32)
        return (codes,)


# ---------------------------------------------------------------------- the trainer
