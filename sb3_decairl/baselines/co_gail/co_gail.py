"""Co-GAIL (Wang et al., CoRL 2021) built from the package's parts: the MMDP baseline of docs/design.md, 7.

The model, as in the official code (``j96w/cogail``):

- a co-policy: one actor per agent on the **global** state plus a latent strategy code ``z`` (``code_size`` 2),
  drawn per episode uniform in ``[-1, 1]^2`` and carried in the observation by
  :class:`~sb3_decairl.baselines.latent.LatentCodeVecEnv`; the generator is a :class:`CoGAILPPO` (a
  :class:`~sb3_decairl.dec_ppo.DecPPO`) with ``actor_obs="global"``, so actors and critic see ``(s, z)``;
- a recognition net ``q(z | s, a_human)`` (Linear -> 64, ReLU, Linear -> 2, Tanh) inside the policy, trained with the
  policy by one optimizer through two auxiliary losses added to each PPO minibatch loss:
  ``code_loss = code_coef * ||q(s, a_H^pi) - z||_2`` on rollout samples and
  ``inv_loss = inv_coef * rec(a_H^exp, pi_H(s, q(s, a_H^exp)))`` on expert batches;
- one GAIL discriminator ``D(s, a_joint)`` on the raw global state (without ``z``) and the joint action, trained with
  binary cross-entropy (expert = 1, the sum of the expert rows' and the rollout rows' means) plus a WGAN-style
  gradient penalty on expert/policy interpolates: the shared GAIL part
  (:class:`~sb3_decairl.baselines.gail.PenalizedGAILDiscriminator`, ``bce="sum"``) in the shared round
  (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`), its batches Co-GAIL's passes over the
  rollout (:meth:`CoGAIL._discriminator_batches`);
- the generator reward ``log D - log(1 - D)`` (the logit, the part's ``gen_reward="logit"``) divided by the square root
  of a running variance of discounted returns (:class:`ReturnNormalizer`);
- a behaviour-cloning warm start with ``z`` uniform random per demonstration row.

This is **not** a decentralized method: every actor reads the whole global state (and ``z``). At deployment the robot
needs ``z``; as in the official evaluation it is recovered from the human, ``z_hat = q(s, a_H)``
(:class:`CoGAILAgentPolicy`).
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.utils import get_device
from stable_baselines3.common.vec_env import VecEnv, VecNormalize, unwrap_vec_wrapper

from sb3_decairl.baselines.gail import PenalizedGAILDiscriminator
from sb3_decairl.baselines.latent import DEFAULT_CODE_SIZE, LatentCodeLayout, LatentCodeVecEnv, sample_codes
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import as_vec_env
from sb3_decairl.persistence.archive import load_optimizer_state
from sb3_decairl.common.validation import check_int
from sb3_decairl.configs.baselines import CoGAILConfig
from sb3_decairl.dec_airl.airl import check_state_actions
from sb3_decairl.dec_ppo.json_state import dec_ppo_from_json, dec_ppo_to_json
from sb3_decairl.trainers.adversarial import AdversarialTrainer, Batch
from sb3_decairl.trainers.base import build_vec_env, check_members_hold, generator_kwargs

from sb3_decairl.baselines.co_gail.nets import GAILDiscriminator, RecognitionNet, ReturnNormalizer
from sb3_decairl.baselines.co_gail.policies import CoGAILAgentPolicy, CoGAILPPO

_FORMAT = "sb3_decairl.CoGAIL/1"
DemosLike = JointDemos | str | os.PathLike | Iterable[Any] | Any


class LinearDecay:
    """SB3 schedule ``progress_remaining -> initial * progress_remaining`` (the official ``use_linear_lr_decay``).

    :param initial: the value at the start of training
    """

    def __init__(self, initial: float) -> None:
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * float(progress_remaining)

    def __repr__(self) -> str:
        return f"LinearDecay({self.initial})"


def _decay_of(config: dict[str, Any]) -> dict[str, Any]:
    """The linear learning-rate decay of a file written before schedules were saved as schedules (which stored the
    decay's start as ``learning_rate_decay_from`` and the rate as a constant); nothing for later files."""
    start = config.get("learning_rate_decay_from")
    return {} if start is None else {"learning_rate": LinearDecay(start)}


#: Generator defaults, the official ``configs/exp1_config.py`` scaled to a 300k-step budget: lr 3e-4 with linear decay,
#: Adam eps 1e-5 (in ``DEFAULT_POLICY_KWARGS``), gamma 0.99, GAE lambda 0.95, entropy 0, value coefficient 0.5, max grad
#: norm 0.5, clip 0.2, 10 epochs per rollout over 32 minibatches. The official rollout is 6,000 steps of one process;
#: here it is ``DEFAULT_ROLLOUT_SIZE`` (4,096) transitions, as DecAIRL's, so ``batch_size`` 128 = 4,096 / 32. (The
#: official clipped value loss is not used: SB3's ``clip_range_vf`` is a different rule.)
DEFAULT_GEN_KWARGS: dict[str, Any] = {
    "learning_rate": LinearDecay(3e-4),
    "batch_size": 128,
    "n_epochs": 10,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
}
#: The official ``base_net_small`` co-policy: actor and critic 2x64 Tanh, orthogonal init (DecActorCriticPolicy's
#: defaults), Adam eps 1e-5; actors on the global state.
DEFAULT_POLICY_KWARGS: dict[str, Any] = {
    "net_arch": {"pi": [64, 64], "vf": [64, 64]},
    "optimizer_kwargs": {"eps": 1e-5},
}


# ---------------------------------------------------------------------- pieces

#: what :attr:`CoGAIL.discriminator` answered for as the net it was before it became the round's part (taken from the
#: part's net, :attr:`CoGAIL.reward_net`, with a ``DeprecationWarning``)
_EARLIER_NET_FACE = frozenset({
    "agent_layout", "buffers", "config", "eval", "forward", "input_vectors", "load_state_dict", "logits_from_inputs",
    "modules", "named_parameters", "parameters", "requires_grad_", "state_dict", "to", "train", "training", "zero_grad",
})


class _CoGAILDiscriminator(PenalizedGAILDiscriminator):
    """Co-GAIL's discriminator part, the shared GAIL one, which for a release also answers for the net
    (:class:`GAILDiscriminator`) that ``CoGAIL.discriminator`` was before: calling it and the net's methods
    (:data:`_EARLIER_NET_FACE`) reach :attr:`net` with a ``DeprecationWarning``. (``discriminator.net`` is the
    ``GAILDiscriminator`` itself now, not its inner state-action net.)"""

    def _earlier_face(self, name: str) -> None:
        warnings.warn(f"CoGAIL.discriminator is the round's discriminator part now; its net is CoGAIL.reward_net "
                      f"(discriminator.{name} on the part will be removed)", DeprecationWarning, stacklevel=3)

    def __call__(self, *args: Any, **kwargs: Any) -> th.Tensor:
        self._earlier_face("__call__")
        return self.net(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:  # only for names the part does not have
        if name not in _EARLIER_NET_FACE or "net" not in self.__dict__:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        self._earlier_face(name)
        return getattr(self.__dict__["net"], name)


class CoGAIL(AdversarialTrainer):
    """Co-GAIL with the trainers' face: ``CoGAIL(env, demos, **kw).learn(T)``, ``predict``, ``save``/``load``, ``agent_policy``.

    From the trainer base (:class:`~sb3_decairl.trainers.base.DemoTrainer`) it takes the demonstration handling
    (sources, masks, usable rows), the behaviour-cloning warm start, ``learn`` (callbacks, progress bar, tensorboard,
    all through the generator's ``learn``), the SB3 face and the file's reader and writer; from the adversarial base
    (:class:`~sb3_decairl.trainers.adversarial.AdversarialTrainer`) the round
    (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`: the discriminator's updates on each
    (expert, rollout) batch pair, then the relabelling), run from DecPPO's reward hook (:meth:`_relabel`), which strips
    ``z`` from the rollout's observations first and scales the round's rewards with the return normalizer after. It
    builds its own parts: the code wrapper, a :class:`CoGAILPPO` generator and the discriminator part, the shared
    :class:`~sb3_decairl.baselines.gail.PenalizedGAILDiscriminator` with the official loss (``bce="sum"``) and reward
    (``gen_reward="logit"``) on a :class:`GAILDiscriminator` net (:attr:`reward_net`); its batches are the official
    passes over the rollout (:meth:`_discriminator_batches`).

    Defaults follow the official code (``configs/exp1_config.py``, ``algo/gail.py``), scaled to a 300k-step budget:
    see ``DEFAULT_GEN_KWARGS``; discriminator 2x64 Tanh, Adam lr 1e-3, batches of 128 (``gail_batch_size``), 5 epochs
    over each rollout (``gail_epoch``) after 50-epoch warm-up rounds (official: the first 10 of ~1,000 updates, 1%;
    here the first round of ~73); BC 30 epochs (exp1's ``bc_pretrain_steps``) of batches of 128 at the policy's lr
    3e-4 (the official BC steps the agent's optimizer).

    :param env: the joint env (a VecEnv, a gymnasium env or a registered id); it is wrapped in
        :class:`~sb3_decairl.baselines.latent.LatentCodeVecEnv` (``VecNormalize`` is not supported)
    :param demos: expert demonstrations (as :class:`~sb3_decairl.DecAIRL` accepts them), on the raw state
    :param policy: the generator's policy (``"CoGAILPolicy"``)
    :param gen_algo: a ready :class:`CoGAILPPO` (as :meth:`load` builds it); built from the other arguments when ``None``
    :param code_size: width of ``z``
    :param code_agent: the human, whose action ``q`` reads and whose slice carries ``z`` (default ``"human"``, else the
        last agent)
    :param code_coef: weight of the code (forward consistency) loss
    :param inv_coef: weight of the inverse (backward reconstruction) loss
    :param demo_batch_size: expert and generator rows per discriminator step, and expert rows per inverse-loss batch
    :param disc_epochs: passes of the discriminator over each rollout (in batches of ``demo_batch_size``)
    :param disc_warmup_rounds: the first rounds use ``disc_warmup_epochs`` passes instead
    :param disc_warmup_epochs: passes of the warm-up rounds
    :param disc_lr: Adam learning rate of the discriminator
    :param disc_hid_sizes: hidden sizes of the discriminator
    :param disc_activation: activation of the discriminator
    :param grad_penalty: lambda of the gradient penalty
    :param action_mask_fn: global obs -> joint masks of the expert rows (only for envs without ``action_masks`` rules;
        see :class:`~sb3_decairl.DecAIRL`)
    :param n_envs: copies when ``env`` is an id
    :param policy_kwargs: policy arguments, merged over ``DEFAULT_POLICY_KWARGS``
    :param seed: seed of everything (generator, codes, discriminator, batches)
    :param verbose: SB3 verbosity
    :param tensorboard_log: tensorboard folder
    :param device: torch device
    :param bc_epochs: behaviour-cloning epochs before the first round (``0``: none); ``z`` uniform random per row
    :param bc_batch_size: rows per BC step
    :param bc_lr: Adam learning rate of BC
    :param gen_kwargs: further CoGAILPPO arguments, over ``DEFAULT_GEN_KWARGS``; ``n_steps`` defaults to
        ``ceil(DEFAULT_ROLLOUT_SIZE / n_envs)``
    """

    file_layout = ("co_gail.json", _FORMAT, ("generator.pth", "tensors.pth"))
    #: the settings the file stores (:class:`~sb3_decairl.configs.CoGAILConfig`: their checks and schema entries)
    config_class = CoGAILConfig

    def __init__(  # noqa: PLR0913 - the trainer's options
        self,
        env: gym.Env | VecEnv | str | None,
        demos: DemosLike | None,
        policy: str | type = "CoGAILPolicy",
        gen_algo: CoGAILPPO | None = None,
        code_size: int = DEFAULT_CODE_SIZE,
        code_agent: str | None = None,
        code_coef: float = 0.1,
        inv_coef: float = 0.1,
        demo_batch_size: int = 128,
        disc_epochs: int = 5,
        disc_warmup_rounds: int = 1,
        disc_warmup_epochs: int = 50,
        disc_lr: float = 1e-3,
        disc_hid_sizes: Sequence[int] = (64, 64),
        disc_activation: str = "tanh",
        grad_penalty: float = 10.0,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        n_envs: int = 32,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: th.device | str = "auto",
        bc_epochs: int = 30,
        bc_batch_size: int = 128,
        bc_lr: float = 3e-4,
        **gen_kwargs: Any,
    ) -> None:
        CoGAILConfig.from_kwargs(locals()).apply_to(self)  # the settings the file stores, checked
        self._start_bc()
        check_int("n_envs", n_envs, minimum=1)
        for name in ("gen_reward", "reward_net", "reward_hid_sizes", "n_disc_updates_per_round", "gen_algo_reward"):
            if name in gen_kwargs:
                raise TypeError(f"{name} is an argument of the AIRL trainers; Co-GAIL's discriminator is GAIL's (see disc_*)")
        self.seed = seed
        self.verbose = verbose
        #: rounds (rollout + discriminator update) run so far
        self.n_rounds = 0
        # the stream of the discriminator's batches and their mixing weights
        self._rng = np.random.default_rng(seed)
        # the inverse loss's expert batches: a stream of its own (the prime keeps it apart from those seeded by `seed`)
        self._inv_rng = np.random.default_rng(None if seed is None else seed + 7_919)

        if gen_algo is None:
            venv = self._wrap_env(build_vec_env(env, n_envs, seed), code_size, code_agent, seed)
            kwargs = generator_kwargs(DEFAULT_GEN_KWARGS, gen_kwargs, venv.num_envs)
            user_policy_kwargs = dict(policy_kwargs or {})
            optimizer_kwargs = {**DEFAULT_POLICY_KWARGS["optimizer_kwargs"], **user_policy_kwargs.pop("optimizer_kwargs", {})}
            gen_algo = CoGAILPPO(
                policy,
                venv,
                policy_kwargs={
                    **DEFAULT_POLICY_KWARGS,
                    **user_policy_kwargs,
                    "optimizer_kwargs": optimizer_kwargs,
                    "latent": venv.codes_layout.to_dict(),
                },
                code_coef=code_coef,
                inv_coef=inv_coef,
                seed=seed,
                verbose=verbose,
                tensorboard_log=tensorboard_log,
                device=device,
                **kwargs,
            )
        elif gen_kwargs:
            raise TypeError(f"gen_kwargs {sorted(gen_kwargs)} are for building a generator; gen_algo was given")
        if not isinstance(gen_algo, CoGAILPPO):
            raise TypeError(f"gen_algo must be a CoGAILPPO, got {type(gen_algo).__name__}")
        self.latent: LatentCodeLayout = gen_algo.policy.latent
        #: the raw layout (demonstrations, metrics, the discriminator); the policy's is ``latent.augmented``
        agent_layout: AgentLayout = self.latent.raw
        net = GAILDiscriminator(agent_layout, disc_hid_sizes, disc_activation).to(
            gen_algo.device if device == "auto" else get_device(device))
        #: the round's discriminator part (its net :attr:`reward_net`, its optimizer :attr:`disc_optimizer`)
        self.discriminator = _CoGAILDiscriminator(net, th.optim.Adam(net.parameters(), lr=self.disc_lr), self.grad_penalty,
                                                  self._rng, bce="sum", gen_reward="logit")
        self.normalizer = ReturnNormalizer(gen_algo.gamma, gen_algo.n_envs)
        self._expert_tensors: tuple[th.Tensor, th.Tensor] | None = None
        self._attach(gen_algo, agent_layout, demos, device, action_mask_fn)
        self.gen_algo.expert_batch_fn = self._inverse_loss_batch

    # ------------------------------------------------------------------ env and demonstrations
    @staticmethod
    def _wrap_env(venv: VecEnv, code_size: int, code_agent: str | None, seed: int | None) -> LatentCodeVecEnv:
        if isinstance(venv, LatentCodeVecEnv):
            return venv
        if unwrap_vec_wrapper(venv, VecNormalize) is not None:
            raise ValueError(
                "CoGAIL does not support VecNormalize: the latent code wrapper must see (and DecPPO store) the raw "
                "observations; pass the env without VecNormalize"
            )
        return LatentCodeVecEnv(venv, code_size=code_size, code_agent=code_agent, seed=seed)

    def _raw_env(self) -> VecEnv | None:
        """The env under the code wrapper (the raw joint states: the demonstrations', the discriminator's)."""
        env = self.gen_algo.env
        return env.venv if isinstance(env, LatentCodeVecEnv) else env

    def _read_env_rules(self) -> None:
        """The env's mask rule; no perception rules, which act on the raw joint observation while Co-GAIL's
        policy reads the code-extended one."""
        super()._read_env_rules()
        self._env_state_rule = self._env_perception_rule = None

    def _demos_changed(self) -> None:
        """Keep the demonstrations as tensors, for the discriminator and the inverse loss."""
        demos = self.demos
        self._expert_tensors = None if demos is None else self._state_action_tensors(demos.obs, demos.acts)

    def set_env(self, env: VecEnv, force_reset: bool = True) -> None:
        """Train on another (compatible) env; it is wrapped with a new code generator (seeded by ``seed``)."""
        venv = self._wrap_env(as_vec_env(env), self.latent.code_size, self.latent.code_agent, self.seed)
        super().set_env(venv, force_reset=force_reset)
        self.normalizer = ReturnNormalizer(self.gen_algo.gamma, venv.num_envs)

    def _inverse_loss_batch(self, n: int) -> tuple[th.Tensor, th.Tensor, np.ndarray | None]:
        """``n`` usable expert rows for the inverse loss: raw states, the human's actions and the joint masks."""
        if self._expert_tensors is None or self._expert_rows is None:
            raise ValueError("the inverse loss needs demonstrations")
        rows = self._expert_rows
        idx = self._inv_rng.choice(rows, size=n, replace=n > len(rows))
        obs, acts = self._expert_tensors[0], self._expert_tensors[1]
        idx_t = th.as_tensor(idx, device=self.device)
        human = self.agent_layout.split_actions(acts[idx_t])[self.latent.agent_index]
        return obs[idx_t], human, None if self._expert_masks is None else self._expert_masks[idx]

    # ------------------------------------------------------------------ behaviour cloning
    def _bc_demo_obs(self) -> np.ndarray:
        """The demonstration states with ``z ~ U[-1, 1]^2`` drawn per row for the warm start (the actors read
        ``(s, z)``), drawn once per warm start from a generator seeded by ``seed``."""
        # a stream of its own (the prime keeps it apart from those seeded by `seed` itself)
        rng = np.random.default_rng(None if self.seed is None else self.seed + 3_571)
        return self.latent.add_code(self.demos.obs, sample_codes(rng, len(self.demos), self.latent.code_size))

    # ------------------------------------------------------------------ the round
    def _relabel(
        self, obs: np.ndarray, acts: np.ndarray, next_obs: np.ndarray, dones: np.ndarray, **_: Any
    ) -> np.ndarray:
        """DecPPO's reward hook: the rollout on the raw states (``z`` stripped), the round on it
        (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`: the discriminator's updates on
        :meth:`_discriminator_batches`, then the logit of every row), the logits scaled by the return normalizer; the
        discriminator's measures logged."""
        raw = self.latent.strip_code(np.asarray(obs, dtype=np.float32))
        logits = self._round(self._disc_batch(*self._state_action_tensors(raw, acts)))
        rewards = self.normalizer(logits.cpu().numpy(), dones)
        self.n_rounds += 1
        if getattr(self.gen_algo, "_logger", None) is not None:
            logger = self.gen_algo.logger
            for key, value in self._disc_stats.items():
                logger.record(f"disc/{key}", value)
            logger.record("disc/logit_mean", self.discriminator.relabel_stats["learned_reward_mean"])
            logger.record("disc/return_std", float(np.sqrt(self.normalizer.rms.var)))
        return rewards

    def _disc_batch(self, obs: th.Tensor, acts: th.Tensor) -> Batch:
        """Rows as the discriminator reads them: raw states and joint actions (no ``log pi`` term: zeros)."""
        return Batch((obs, acts), th.zeros(obs.shape[0], device=obs.device))

    def _expert_batch(self, idx: np.ndarray) -> Batch:
        """Demonstration rows ``idx`` as the discriminator reads them (raw states, joint actions)."""
        obs, acts = self._expert_tensors  # type: ignore[misc]
        idx_t = th.as_tensor(idx, device=self.device)
        return self._disc_batch(obs[idx_t], acts[idx_t])

    def _discriminator_batches(self, rollout: Batch) -> list[tuple[Batch, Batch]]:
        """The round's (expert, rollout) batch pairs, Co-GAIL's passes over the rollout (the official ``update``):
        ``disc_epochs`` passes (``disc_warmup_epochs`` in the first ``disc_warmup_rounds`` rounds), each a permutation
        of the rollout's rows cut into full batches of ``demo_batch_size`` rows (all rows where the rollout is
        smaller), each against as many usable expert rows (drawn with replacement where those are fewer) with the
        mixing weights of its gradient penalty (:attr:`~sb3_decairl.trainers.adversarial.Batch.mix_weights`).

        Every draw is made here, before any update, from the trainer's stream in the order of the passes: per pass the
        permutation, then per batch the expert rows and the mixing weights. The draws do not depend on the updates, so
        drawing them ahead gives the numbers of drawing them pass by pass between the updates."""
        epochs = self.disc_warmup_epochs if self.n_rounds < self.disc_warmup_rounds else self.disc_epochs
        n_gen = len(rollout)
        n = min(self.demo_batch_size, n_gen)
        rows = self._disc_expert_rows()
        draws = []
        for _ in range(epochs):
            order = self._rng.permutation(n_gen)
            for start in range(0, n_gen - n + 1, n):
                expert_rows = self._rng.choice(rows, size=n, replace=n > len(rows))
                draws.append((order[start : start + n], expert_rows, self._rng.uniform(size=n)))
        if not draws:
            return []
        expert = dataclasses.replace(
            self._expert_batch(np.concatenate([e for _, e, _ in draws])),
            mix_weights=th.as_tensor(np.concatenate([a for *_, a in draws]), dtype=th.float32, device=self.device),
        )
        return [(expert.rows(slice(i * n, (i + 1) * n)), rollout.rows(th.as_tensor(gen_idx, device=self.device)))
                for i, (gen_idx, _, _) in enumerate(draws)]

    def disc_step(
        self, expert_obs: th.Tensor, expert_acts: th.Tensor, gen_obs: th.Tensor, gen_acts: th.Tensor, alpha: th.Tensor
    ) -> float:
        """Deprecated: one discriminator step on these rows, ``BCE(expert, 1) + BCE(generator, 0) + gradient penalty``
        (official ``update``) at the mixing weights ``alpha``; the round's step is the part's
        ``discriminator.update(expert, generated)`` (the weights in ``expert.mix_weights``).

        :return: the loss (the cross-entropy and the penalty)
        """
        warnings.warn("CoGAIL.disc_step is deprecated: the round's step is CoGAIL.discriminator.update(expert, "
                      "generated), with the mixing weights in expert.mix_weights", DeprecationWarning, stacklevel=2)
        expert = dataclasses.replace(self._disc_batch(expert_obs, expert_acts), mix_weights=alpha)
        stats = self.discriminator.update(expert, self._disc_batch(gen_obs, gen_acts))
        return stats["loss"] + stats["grad_penalty"]

    def disc_logits(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """``log D - log(1 - D)`` of raw states and joint actions (eval mode: statistics untouched, no gradient)."""
        net = self.reward_net
        net.eval()
        with th.no_grad():
            out = net(obs, acts)
        net.train()
        return out

    # ------------------------------------------------------------------ what the user gets
    def _state_action_tensors(self, obs: np.ndarray, acts: np.ndarray) -> tuple[th.Tensor, th.Tensor]:
        act_dtype = th.long if self.agent_layout.is_discrete else th.float32
        return (
            th.as_tensor(np.asarray(obs), dtype=th.float32, device=self.device),
            th.as_tensor(np.asarray(acts), dtype=act_dtype, device=self.device),
        )

    def _raw_obs(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1:] == (self.latent.augmented.global_obs_dim,):
            return self.latent.strip_code(obs)
        self.agent_layout.check_obs(obs, "obs")
        return obs

    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """The GAIL reward ``log D - log(1 - D)`` (the discriminator's logit, unscaled) of raw states and joint actions,
        checked as :meth:`~sb3_decairl.DecAIRL.reward` checks them (observations may carry the code; it is dropped)."""
        raw, acts = check_state_actions(self.agent_layout, self._raw_obs(obs), acts)
        single = raw.ndim == 1
        obs_t, acts_t = self._state_action_tensors(
            raw.reshape(-1, raw.shape[-1]), np.asarray(acts).reshape(-1, self.agent_layout.joint_action_dim)
        )
        out = self.disc_logits(obs_t, acts_t).cpu().numpy()
        return out[0] if single else out

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
        **kwargs: Any,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint actions of the co-policy on raw global states (SB3's ``predict``), for metrics and rollouts.

        The code is ``z = 0`` (the centre of the codes seen in training) unless ``state = (z [B, code_size],)`` is
        given; ``state`` is returned unchanged and ``episode_start`` is not used. Augmented observations
        (``[s, z]``, as the training env returns) are taken as they are.

        :param observation: raw global states ``[B, d]`` or ``[d]`` (or augmented ones)
        :param state: ``(z,)`` codes per row, or ``None``
        :param episode_start: unused
        :param deterministic: most likely actions
        :param action_masks: joint action masks ``[B, sum_i n_i]``
        """
        return self.gen_algo.predict(observation, state, episode_start, deterministic, action_masks=action_masks, **kwargs)

    def agent_policy(self, name: str) -> CoGAILAgentPolicy:  # type: ignore[override]
        """One agent's policy for deployment next to a person: global state in, ``z`` recovered from the human.

        See :class:`CoGAILAgentPolicy` (not decentralized: the actor reads the whole global state).
        """
        recognition = RecognitionNet(
            self.agent_layout.global_obs_dim, self.agent_layout.action_spaces[self.latent.agent_index], self.latent.code_size,
            self.gen_algo.policy.recognition_hidden,
        )
        recognition.load_state_dict({k: v.detach().cpu().clone() for k, v in self.gen_algo.policy.recognition.state_dict().items()})
        return CoGAILAgentPolicy(self.gen_algo.agent_policy(name), recognition, self.latent)

    @property
    def policies(self) -> dict[str, CoGAILAgentPolicy]:  # type: ignore[override]
        """Every agent's deployment policy (:meth:`agent_policy`)."""
        return {agent: self.agent_policy(agent) for agent in self.agent_layout.agents}

    # ------------------------------------------------------------------ persistence
    def _file_contents(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """``co_gail.json`` (configuration and the generator as JSON, :func:`~sb3_decairl.dec_ppo.json_state.dec_ppo_to_json`;
        the learning-rate decay is stored as a schedule), ``generator.pth`` (the policy, which holds the recognition
        net, and its optimizer) and ``tensors.pth`` (the discriminator, its optimizer and the return normalizer)."""
        generator, gen_tensors = dec_ppo_to_json(self.gen_algo)
        config = {
            "format": _FORMAT,
            "latent": self.latent.to_dict(),
            "discriminator": self.reward_net.config(),
            **CoGAILConfig.json_of(self),
            "seed": self.seed,
            "bc_done": self.bc_done,
            "n_rounds": self.n_rounds,
            "generator": generator,
            "code_coef": self.gen_algo.code_coef,
            "inv_coef": self.gen_algo.inv_coef,
        }
        tensors = {
            "discriminator": self.reward_net.state_dict(),
            "disc_optimizer": self.disc_optimizer.state_dict(),
            "return_normalizer": self.normalizer.state_dict(),
        }
        return config, {"generator.pth": gen_tensors, "tensors.pth": tensors}

    @classmethod
    def _from_file(
        cls,
        config: dict[str, Any],
        members: dict[str, Any],
        path: os.PathLike[str],
        *,
        env: VecEnv | None,
        demos: Any,
        device: th.device | str,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None,
        overrides: dict[str, Any],
    ) -> CoGAIL:
        """The trainer of a file (:meth:`load`): ``env``, when given, is the raw joint env, wrapped with the code."""
        check_members_hold(path, members, {"generator.pth": ("policy", "policy.optimizer"),
                                           "tensors.pth": ("discriminator", "disc_optimizer", "return_normalizer")})
        gen_tensors, tensors = members["generator.pth"], members["tensors.pth"]
        latent = LatentCodeLayout.from_dict(config["latent"])
        venv = None if env is None else cls._wrap_env(env, latent.code_size, latent.code_agent, config["seed"])
        gen_algo = dec_ppo_from_json(
            config["generator"], gen_tensors, venv, device=device, algo_class=CoGAILPPO,
            overrides={"code_coef": config["code_coef"], "inv_coef": config["inv_coef"], **_decay_of(config), **overrides},
        )
        disc = config["discriminator"]
        trainer = cls(
            None,
            demos,
            gen_algo=gen_algo,
            disc_hid_sizes=disc["hid_sizes"],
            disc_activation=disc["activation"],
            action_mask_fn=action_mask_fn,
            seed=config["seed"],
            device=device,
            **CoGAILConfig.kwargs_of_file(config),
        )
        trainer.reward_net.load_state_dict(tensors["discriminator"])
        load_optimizer_state(trainer.disc_optimizer, tensors["disc_optimizer"])
        trainer.normalizer.load_state_dict(tensors["return_normalizer"])
        trainer.bc_done = bool(config["bc_done"])
        trainer.n_rounds = int(config["n_rounds"])
        return trainer
