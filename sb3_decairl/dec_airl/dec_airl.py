"""Dec-AIRL (the paper's Algorithm 1) as an ``imitation``-style adversarial trainer around DecPPO.

One round (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`): DecPPO collects a rollout with the
current decentralized policies -> the discriminator ``D = sigmoid(f - log pi)``
(:class:`~sb3_decairl.dec_airl.discriminator.AIRLDiscriminator`) is trained on that rollout (label 0) and on expert
demonstrations (label 1) -> the rollout is relabelled with the generator reward -> DecPPO updates its actors and
centralized critic, with the behaviour-cloning term (:class:`~sb3_decairl.trainers.bc_loss.BCLoss`) where set. The
round runs inside DecPPO's own ``learn`` through its batched reward hook (:meth:`DecAIRL._relabel`), so callbacks,
progress bars, logging and ``VecNormalize`` behave exactly as in SB3.
"""

from __future__ import annotations

import copy
import io
import os
import warnings
import zipfile
from collections.abc import Callable, Iterable, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch as th
from torch import nn
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos
from sb3_decairl.interop.imitation import make_imitation_reward_net
from sb3_decairl.common.joint_env import as_vec_env
from sb3_decairl.persistence.archive import load_optimizer_state, model_load_path, read_json_member, read_tensor_member
from sb3_decairl.common.uniform_actions import uniform_joint_actions, uniform_log_density
from sb3_decairl.common.validation import check_float, check_int
from sb3_decairl.configs.dec_airl import DEFAULT_BC_STATE_WEIGHTS, DecAIRLConfig
from sb3_decairl.persistence.reading import check_regular_file
from sb3_decairl.demos.sources import as_joint_demos
from sb3_decairl.dec_airl.airl import learned_reward, mixture_log_density, reward_net_inputs
from sb3_decairl.dec_airl.discriminator import AIRLDiscriminator
from sb3_decairl.dec_airl.reward_nets import DEFAULT_REWARD_HID_SIZES, ShapedRewardNet, build_reward_net
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.json_state import dec_ppo_to_json
from sb3_decairl.evaluation.learned_reward import expert_ranking
from sb3_decairl.trainers.adversarial import AdversarialTrainer, Batch, Discriminator
from sb3_decairl.trainers.base import (
    DEFAULT_ROLLOUT_SIZE,
    check_members_hold,
    dec_ppo_generator,
    generator_from_file,
)
from sb3_decairl.trainers.rng_state import json_ready, random_states_to_json, restore_random_states

_FORMAT = "sb3_decairl.DecAIRL/2"
_LEGACY_FORMAT = "sb3_decairl.DecAIRL/1"
_CONFIG_MEMBER = "dec_airl.json"
_GENERATOR_MEMBER = "generator.pth"
_LEGACY_GENERATOR_MEMBER = "generator.zip"
_NETS_MEMBER = "reward_net.pth"



def _family_formats() -> tuple[str, ...]:
    """The formats of the trainers whose files hold :data:`_CONFIG_MEMBER` (the DecAIRL family: DecAIRL, MAAIRL,
    DecGAIL), from the registry: a file of any of them read by another's ``load`` says which trainer it holds."""
    from sb3_decairl import registry

    return tuple(a.file_format for a in registry.owners_of_member(_CONFIG_MEMBER) if a.file_format is not None)


def _reached_states_of(nets: dict[str, Any], agent_layout: AgentLayout) -> np.ndarray | None:
    """The reached demonstration states a file keeps (``bc_state_weights="visited"``), checked: a float32 or float64
    tensor of global states, ``[n, global_obs_dim]``, without gradient."""
    reached = nets.get("bc_reached_states")
    if reached is None:
        return None
    shape = tuple(reached.shape) if isinstance(reached, th.Tensor) else None
    if (
        shape is None
        or reached.dtype not in (th.float32, th.float64)
        or reached.requires_grad
        or len(shape) != 2
        or shape[1] != agent_layout.global_obs_dim
    ):
        got = f"a {reached.dtype} tensor of shape {list(shape)}" if shape is not None else type(reached).__name__
        raise ValueError(f"member {_NETS_MEMBER!r}: 'bc_reached_states' must be a float32 tensor of global states, "
                         f"shape [n, {agent_layout.global_obs_dim}], without gradient; got {got}")
    return reached.detach().cpu().numpy().astype(np.float32)


__all__ = [
    "DEFAULT_BC_STATE_WEIGHTS",
    "DEFAULT_GEN_KWARGS",
    "DEFAULT_POLICY_KWARGS",
    "DEFAULT_ROLLOUT_SIZE",
    "ActorWarmup",
    "DecAIRL",
    "DecAIRLConfig",
]

#: demonstration states on which the learned reward's ranking of the expert's actions is logged every round
RANKING_STATES = 256
#: the separate reward net's training each round (``separate_reward_net``): AIRL steps, expert rows per step (and as
#: many rollout rows), and the share of those rollout rows whose joint action is drawn uniformly
REWARD_NET_UPDATES = 8
REWARD_NET_BATCH_SIZE = 256
REWARD_NET_UNIFORM_SHARE = 0.5
#: the separate reward net's draws: a stream of their own, seeded by the trainer's seed and this
_REWARD_NET_STREAM = 7_927

#: Default DecPPO policy arguments of the generator (merged under the user's ``policy_kwargs``).
DEFAULT_POLICY_KWARGS: dict[str, Any] = {"net_arch": {"pi": [64, 64], "vf": [64, 64]}}
#: Generator defaults (DecPPO arguments). They differ from the paper's (learning rate 3e-4, batch 128,
#: gamma = lambda = 0.95, about 1e5 iterations): lr 1e-3 with batches of 512 and 5 epochs per round of 4,096
#: transitions take larger, fewer steps, made for a 300k-step budget on a CPU (the figures they reach: the docs'
#: benchmark results); gamma 0.99 is the discount of the onion expert (value iteration at 0.99) and of SB3's PPO.
DEFAULT_GEN_KWARGS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "batch_size": 512,
    "n_epochs": 5,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
}


class DecAIRL(AdversarialTrainer):
    """Decentralized adversarial inverse RL: a common reward and one local policy per agent from team demos.

    The settings its file stores (``demo_batch_size`` ... ``uniform_negatives``) are the fields of
    :class:`~sb3_decairl.configs.DecAIRLConfig` (:attr:`config_class`), which checks them, gives their defaults and
    their values in files that predate them, and the file schema's entries of them; the arguments below of the same
    names take the config's defaults (``tests/test_configs.py`` checks it).

    :param env: the joint env (an SB3 ``VecEnv``, a gymnasium env, a registered id such as
        ``"sb3_decairl/OnionSorting-v0"``, or a PettingZoo ``ParallelEnv``, wrapped in ``JointEnv``)
    :param demos: expert demonstrations: :class:`JointDemos`, a ``.npz`` path, imitation's ``Transitions`` /
        ``TransitionsWithRew`` or trajectories (a sequence or a generator of ``Trajectory`` / ``TrajectoryWithRew``)
    :param policy: DecPPO policy (``"DecMlpPolicy"``); used when ``gen_algo`` is ``None``
    :param gen_algo: a ready :class:`DecPPO` generator; built with ``DEFAULT_GEN_KWARGS`` and ``gen_kwargs`` when ``None``
    :param reward_net: a :class:`ShapedRewardNet`; built with ``reward_hid_sizes``/``potential_hid_sizes`` when ``None``
    :param demo_batch_size: expert transitions (and as many generator transitions) per discriminator update
    :param n_disc_updates_per_round: discriminator gradient steps after each rollout
    :param disc_lr: Adam learning rate of the discriminator
    :param gen_reward: generator reward: ``"airl"`` = ``log D - log(1 - D)`` = ``f - log pi`` (paper eq. 2),
        ``"softplus"`` = ``-log(1 - D)`` (the authors' code), ``"shaped"`` = ``f`` (imitation's choice)
    :param reward_hid_sizes: hidden sizes of ``g``
    :param potential_hid_sizes: hidden sizes of ``h`` (default: those of ``g``)
    :param reward_activation: activation of the reward nets
    :param disc_gamma: discount of the shaping term (default: the generator's ``gamma``)
    :param action_mask_fn: override of the masks under which ``log pi`` in the discriminator is computed:
        ``global obs [B, obs_dim] -> joint masks [B, sum_i n_i]``, applied to generator and expert samples alike.
        Not needed for the package's envs or any env with ``action_masks()``: without it, generator samples use
        the masks the rollout acted under, and expert samples the masks recorded in the demonstrations or, for
        demonstrations without them, the env's ``action_mask_rule``. Not saved; pass it again to :meth:`load`.
    :param n_envs: copies when ``env`` is an id (an id with a batched VecEnv, such as the onion line, gets it)
    :param env_kwargs: the env's constructor arguments when ``env`` is an id (e.g. the feeding robot's perception
        model, ``sb3_decairl.envs.feeding.training.FEEDING_TRAINING_ENV_KWARGS``)
    :param vec_env: where the copies run when ``env`` is an id: ``None`` (default: the id's batched VecEnv where it
        has one, else a ``DummyVecEnv`` in this process), ``"dummy"``, or ``"subproc"``: the copies spread over
        ``n_workers`` worker processes (:class:`~sb3_decairl.common.worker_vec_env.WorkerVecEnv`; the same
        transitions for the same seed, whatever the number of workers). Ignored, as ``n_envs``, for an env that is
        not an id; not saved (pass it to :meth:`load`'s env as you build it)
    :param n_workers: worker processes with ``vec_env="subproc"`` (default: the machine's cores, at most ``n_envs``)
    :param policy_kwargs: DecPPO policy kwargs, merged over ``DEFAULT_POLICY_KWARGS``
        (``net_arch=dict(pi=[64, 64], vf=[64, 64])``)
    :param seed: seed of the generator, the discriminator and the demo sampling
    :param verbose: SB3 verbosity
    :param tensorboard_log: tensorboard folder of the generator's logger
    :param device: torch device
    :param bc_epochs: behaviour-cloning warm start: epochs over the demonstrations that fit each agent's actor to
        its demonstrated actions (maximum likelihood on its own observation: the Gaussian log-prob for Box agents,
        the masked categorical for Discrete ones) before the first adversarial round. ``0`` (default) is the
        paper's method. Only actor parameters change (the critic and the reward net do not), and each actor
        still reads only its agent's slice, so decentralization is kept. See :meth:`pretrain_bc`.
    :param bc_batch_size: demonstration rows per behaviour-cloning gradient step (warm start) and per draw of the
        behaviour-cloning term
    :param bc_lr: Adam learning rate of behaviour cloning
    :param bc_coef: weight of the behaviour-cloning term: ``bc_coef`` times the behaviour-cloning loss of a fresh
        batch of demonstration rows is added to every minibatch loss of the generator (see :meth:`bc_term`), so
        that the actors keep the demonstrated actions while the learned reward shapes the rest (BC-regularized
        adversarial imitation, as in DAPG and GAIL+BC). ``1.0`` by default (why: docs/notes/bc_term.md); ``0`` is
        the paper's method.
    :param bc_state_weights: how the behaviour-cloning term draws its rows (see :meth:`bc_row_probabilities` and
        :mod:`sb3_decairl.common.bc_row_weights`); ``None`` is :data:`DEFAULT_BC_STATE_WEIGHTS`. ``"visited"``
        (default): balanced over the demonstrated states
        the learner reaches in its rollouts (each reached state weighs alike, however often the expert repeats it),
        a row at a state it never reaches (a corrupted state the env does not produce) weighing as an average row.
        Where the learner reaches too few demonstrated states to move the weights (continuous states, mostly), the
        draws are the uniform ones. ``"uniform"``: every row alike (files from before the option draw so).
        ``"balanced"``: every distinct demonstrated state alike, which weighs up recording errors too (docs/design.md,
        3.1; the measurements: docs/notes/bc_term.md).
    :param bc_balance_states: deprecated: ``True`` is ``bc_state_weights="balanced"``, ``False``
        ``bc_state_weights="uniform"`` (what they drew; not with ``bc_state_weights``)
    :param normalize_obs: put the env under ``VecNormalize`` (observations only: the rewards are relabelled) when
        DecAIRL builds the generator; the statistics are saved in the trainer's file. For continuous domains whose
        observations mix metres, radians and newtons (feeding); the onion line's one-hot features need none.
    :param freeze_obs_stats: with observation normalization, fit the statistics to the demonstration states once,
        before the warm start, and keep them fixed: the warm-started actors act under the scaling they were fitted
        under, and a rollout's outliers do not move it
    :param normalize_gen_reward: standardize the generator's rewards with running statistics, clipped to
        ``[-10, 10]`` (as imitation's ``NormalizedRewardNet``): the learned reward's scale is large and moves with the
        discriminator, and the critic fits standardized returns much better. Saved with the trainer.
    :param actor_warmup_steps: env steps (counted from 0, so a resumed run keeps its place) during which the actors
        stay fixed and only the critic and the discriminator learn: after a BC warm start the critic is untrained and
        PPO steps on its noise walk the narrow warm-started policies away from the demonstrations
    :param warmup_learning_rate: the generator's learning rate during the actor warm-up (the critic's only);
        ``None``: unchanged
    :param uniform_negatives: the share, in ``[0, 1)``, of each discriminator update's rollout rows whose joint action
        is replaced by one drawn uniformly (over the valid actions under the rows' masks, or in the action box); the
        logit then subtracts the log-density of that mixture, ``log((1 - share) pi(a|s) + share u(a|s))``, on the
        expert and the rollout rows alike, so the discriminator's optimum is AIRL's (``f`` tends to the expert's log
        policy) while ``f`` is trained on actions the policy no longer takes. ``0``: AIRL's discriminator unchanged.
        With a joint ``log pi`` only (not MA-AIRL's per-agent one, nor a GAIL discriminator).
    :param separate_reward_net: the learned reward (:meth:`reward`, :attr:`reward_net`, :meth:`discriminator_logits`,
        :func:`~sb3_decairl.interop.imitation.reward_fn_of`) is a reward net of its own, trained beside the
        discriminator that gives the generator its rewards: each round, :data:`REWARD_NET_UPDATES` AIRL steps on
        :data:`REWARD_NET_BATCH_SIZE` expert rows and as many rows of the same rollout, :data:`REWARD_NET_UNIFORM_SHARE`
        of those with a uniformly drawn joint action (the mixture's density in the logit, as ``uniform_negatives``
        does). It starts as a copy of the discriminator's initial net (``reward_net``, when given, is the
        discriminator's) and draws from a stream of its own, so the policies are those of
        ``separate_reward_net=False``, bit for bit; only the reward differs (docs/benchmarks.md, "The learned
        reward"). ``False``: the reward is the discriminator's own ``g`` (as in files before the option). ``None``
        (default): ``True`` where the discriminator's logit has AIRL's joint ``log pi`` (DecAIRL), ``False`` otherwise
        (MAAIRL's per-agent logits, DecGAIL's GAIL one, which take ``False`` only). Not a config field: its default
        depends on the class, and DecGAIL's format holds every field of its config
    :param reward_negatives: transitions the separate reward net takes its negatives from in place of the rollout's
        (:attr:`reward_negatives`): states a learner from scratch visits, such as a random team's,
        ``JointDemos.record(env, RandomTeam(env, seed=s), n_pairs=50_000)``; ``None`` (default): the rollout's. Not
        saved; set it again after :meth:`load`
    :param gen_kwargs: further DecPPO arguments (``n_steps``, ``learning_rate``, ``use_sde``, ...); they
        override ``DEFAULT_GEN_KWARGS`` (which differ from the paper's settings, see there for why).
        ``n_steps`` defaults to ``ceil(DEFAULT_ROLLOUT_SIZE / n_envs)``. rl-zoo3 passes them as keyword arguments.
    """

    file_layout = (_CONFIG_MEMBER, _FORMAT, (_GENERATOR_MEMBER, _NETS_MEMBER))
    #: the generator's algorithm (baselines swap in their own DecPPO subclass)
    generator_class: ClassVar[type[DecPPO]] = DecPPO
    #: the settings the file stores (a subclass with settings of its own names its config, a subclass of
    #: :class:`DecAIRLConfig`; the constructor checks DecAIRL's part, the subclass its own)
    config_class: ClassVar[type[DecAIRLConfig]] = DecAIRLConfig
    #: the fine-tuning options' defaults (constructor arguments; see there)
    freeze_obs_stats = False
    normalize_gen_reward = False
    actor_warmup_steps = 0
    warmup_learning_rate: float | None = None
    uniform_negatives = 0.0

    def __init__(
        self,
        env: gym.Env | VecEnv | str | None,
        demos: JointDemos | str | os.PathLike | Iterable[Any] | Any | None,
        policy: str | type = "DecMlpPolicy",
        gen_algo: DecPPO | None = None,
        reward_net: ShapedRewardNet | None = None,
        demo_batch_size: int = 1024,
        n_disc_updates_per_round: int = 2,
        disc_lr: float = 1e-3,
        gen_reward: str = "airl",
        reward_hid_sizes: Sequence[int] = DEFAULT_REWARD_HID_SIZES,
        potential_hid_sizes: Sequence[int] | None = None,
        reward_activation: str = "relu",
        disc_gamma: float | None = None,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        n_envs: int = 32,
        env_kwargs: dict[str, Any] | None = None,
        vec_env: str | None = None,
        n_workers: int | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: th.device | str = "auto",
        bc_epochs: int = 0,
        bc_batch_size: int = 256,
        bc_lr: float = 1e-3,
        bc_coef: float = 1.0,
        bc_state_weights: str | None = None,
        bc_balance_states: bool | None = None,
        normalize_obs: bool = False,
        freeze_obs_stats: bool = False,
        normalize_gen_reward: bool = False,
        actor_warmup_steps: int = 0,
        warmup_learning_rate: float | None = None,
        uniform_negatives: float = 0.0,
        separate_reward_net: bool | None = None,
        reward_negatives: JointDemos | str | os.PathLike | Any | None = None,
        _init_setup_model: bool = True,
        **gen_kwargs: Any,
    ) -> None:
        if bc_balance_states is not None:
            warnings.warn('DecAIRL\'s bc_balance_states is deprecated: bc_balance_states=True is bc_state_weights="balanced"',
                          DeprecationWarning, stacklevel=2)
            if bc_state_weights is not None:
                raise TypeError("give DecAIRL bc_state_weights only (bc_balance_states is its earlier form)")
            if not isinstance(bc_balance_states, (bool, np.bool_)):
                raise TypeError(f"bc_balance_states must be a bool, got {type(bc_balance_states).__name__}")
            bc_state_weights = "balanced" if bc_balance_states else "uniform"
        # the settings the file stores, checked by their config (DecAIRL's: a subclass checks its own before this)
        settings = DecAIRLConfig.from_kwargs(locals())
        settings.apply_to(self)
        self._start_bc()
        check_int("n_envs", n_envs, minimum=1)
        if not isinstance(normalize_obs, (bool, np.bool_)):
            raise TypeError(f"normalize_obs must be a bool, got {normalize_obs!r}")
        if normalize_obs and gen_algo is not None:
            raise TypeError("normalize_obs applies when DecAIRL builds the generator; wrap gen_algo's env in VecNormalize")
        self._gen_reward_rms = RunningMeanStd(shape=())
        if disc_gamma is not None:
            check_float("disc_gamma", disc_gamma, minimum=0.0, maximum=1.0)
        self.seed = seed
        self.verbose = verbose
        self._rng = np.random.default_rng(seed)

        gen_algo = dec_ppo_generator(
            self.generator_class, gen_algo, policy, env, n_envs=n_envs, env_kwargs=env_kwargs, seed=seed,
            vec_env=vec_env, n_workers=n_workers,
            normalize_obs=normalize_obs, policy_kwargs={**DEFAULT_POLICY_KWARGS, **(policy_kwargs or {})},
            gen_kwargs=gen_kwargs, default_gen_kwargs=DEFAULT_GEN_KWARGS, verbose=verbose,
            tensorboard_log=tensorboard_log, device=device,
        )
        agent_layout: AgentLayout = gen_algo.policy.agent_layout
        if reward_net is None:
            gamma = float(disc_gamma) if disc_gamma is not None else float(gen_algo.gamma)
            reward_net = self._build_reward_net(
                agent_layout,
                hid_sizes=reward_hid_sizes,
                potential_hid_sizes=potential_hid_sizes,
                activation=reward_activation,
                gamma=gamma,
            )
        self._check_reward_net(reward_net)
        if reward_net.agent_layout != agent_layout:
            raise ValueError(f"reward_net layout {reward_net.agent_layout} differs from the env layout {agent_layout}")
        reward_net = reward_net.to(gen_algo.device if device == "auto" else device)
        self.discriminator = self._build_discriminator(reward_net, th.optim.Adam(reward_net.parameters(), lr=self.disc_lr),
                                                       settings.gen_reward)
        joint_log_pi = self.discriminator.reads_log_pi and not getattr(self.discriminator, "per_agent", False)
        if self.uniform_negatives and not joint_log_pi:
            raise ValueError(f"{type(self).__name__} takes no uniform_negatives: its discriminator's logit has no joint "
                             "log pi for the mixture's density")
        if separate_reward_net is None:
            separate_reward_net = joint_log_pi
        if not isinstance(separate_reward_net, (bool, np.bool_)):
            raise TypeError(f"separate_reward_net must be a bool or None, got {separate_reward_net!r}")
        self.separate_reward_net = bool(separate_reward_net)
        if self.separate_reward_net and not joint_log_pi:
            raise ValueError(f"{type(self).__name__} takes separate_reward_net=False only: the separate reward net's "
                             "uniform negatives need the joint log pi of AIRL's logit")
        self.reward_discriminator: Discriminator | None = None
        self._reward_net_rng: np.random.Generator | None = None
        if self.separate_reward_net:
            self._reward_net_rng = np.random.default_rng(None if seed is None else [int(seed), _REWARD_NET_STREAM])
            net = copy.deepcopy(reward_net)  # the discriminator's initial weights: no draw from torch's stream
            self.reward_discriminator = self._build_discriminator(net, th.optim.Adam(net.parameters(), lr=self.disc_lr),
                                                                  settings.gen_reward)
        self._attach(gen_algo, agent_layout, demos, device, action_mask_fn)
        self.reward_negatives = reward_negatives

    def _build_discriminator(self, reward_net: nn.Module, optimizer: th.optim.Optimizer, gen_reward: str) -> Discriminator:
        """The round's discriminator part: AIRL's ``D = sigmoid(f - log pi)`` with the joint ``log pi``."""
        return AIRLDiscriminator(reward_net, optimizer, gen_reward)

    @classmethod
    def _build_reward_net(cls, agent_layout: AgentLayout, **config: Any) -> nn.Module:
        """The discriminator's reward net from its configuration (:meth:`ShapedRewardNet.config`'s keys)."""
        return build_reward_net(agent_layout, **config)

    def _check_reward_net(self, reward_net: Any) -> None:
        if not isinstance(reward_net, ShapedRewardNet):
            raise TypeError(f"reward_net must be a ShapedRewardNet, got {type(reward_net).__name__}")

    # ------------------------------------------------------------------ the round
    def _round_callbacks(self, user: BaseCallback | None) -> BaseCallback | None:
        """The user's callbacks and, with ``actor_warmup_steps``, the :class:`ActorWarmup` that holds the actors."""
        if self.actor_warmup_steps == 0:
            return user
        return CallbackList([c for c in (user, ActorWarmup(self)) if c is not None])

    def _before_rounds(self) -> None:
        """With ``freeze_obs_stats``: the observation statistics, still running, are fitted to the demonstration
        states (as the actors perceive them) and fixed from then on."""
        vec_normalize = self.gen_algo.get_vec_normalize_env()
        if not (self.freeze_obs_stats and vec_normalize is not None and vec_normalize.norm_obs and vec_normalize.training):
            return
        obs = self.demos.obs
        if self._env_perception_rule is not None:
            # a stream of its own for the perceived states (seed + 1: the generator and the demo sampling use seed)
            obs = self._env_perception_rule(obs, np.random.default_rng(None if self.seed is None else self.seed + 1))
        vec_normalize.obs_rms.update(np.asarray(obs, dtype=np.float64)[self._expert_rows])
        vec_normalize.training = False

    def _standardized(self, rewards: th.Tensor) -> th.Tensor:
        """With ``normalize_gen_reward``: the rewards standardized by running statistics (updated with them first)."""
        if not self.normalize_gen_reward:
            return rewards
        values = rewards.detach().cpu().numpy().astype(np.float64).reshape(-1)
        self._gen_reward_rms.update(values)
        scale = np.sqrt(self._gen_reward_rms.var + 1e-8)
        return th.clamp((rewards - float(self._gen_reward_rms.mean)) / float(scale), -10.0, 10.0)

    def _relabel(
        self,
        obs: np.ndarray,
        acts: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
        *,
        terminated: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
        agent_log_probs: np.ndarray | None = None,
    ) -> np.ndarray:
        """DecPPO's reward hook: the rollout as the discriminator reads it (:meth:`_rollout`), the round on it
        (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`: discriminator updates, then the
        generator's rewards), standardized with ``normalize_gen_reward``; the round's measures logged."""
        rollout = self._rollout(obs, acts, next_obs, dones, terminated, action_masks, agent_log_probs)
        rewards = self._standardized(self._round(rollout))
        logger = self.gen_algo.logger
        for key, value in self.discriminator.stats.items():
            logger.record(f"disc/{key}", value)
        if self.reward_discriminator is not None:  # the learned reward's own steps (disc/*: the generator's)
            for key, value in self.reward_discriminator.stats.items():
                logger.record(f"reward_net/{key}", value)
        logger.record("disc/learned_reward_mean", self.discriminator.relabel_stats["learned_reward_mean"])
        logger.record("disc/gen_reward_mean", float(rewards.mean()))
        for key, value in self.reward_ranking().items():
            logger.record(f"reward/{key}", value)
        return rewards.cpu().numpy().astype(np.float32)

    def _rollout(
        self,
        obs: np.ndarray,
        acts: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
        terminated: np.ndarray | None,
        action_masks: np.ndarray | None,
        agent_log_probs: np.ndarray | None,
    ) -> Batch:
        """The rollout's rows as the discriminator reads them, and its true states noted as reached
        (:meth:`note_reached_states`).

        The reward net judges the true states behind the observations (the env's ``true_state_rule``); ``log pi`` is
        the behaviour policy's, as the rollout computed it on what it perceived, under the masks it acted with (with
        ``action_mask_fn``, or without the rollout's log-probs, the current policy's under the generator masks); the
        shaping term uses ``terminated`` (time-limit ends keep ``gamma h(s')``).
        """
        if terminated is None:
            terminated = dones
        states = self._true_states(obs)
        self.note_reached_states(states)
        inputs = reward_net_inputs(self.agent_layout, self.device, states, acts, self._true_states(next_obs), terminated)
        seen = inputs[0] if self._env_state_rule is None else th.as_tensor(np.asarray(obs), dtype=th.float32, device=self.device)
        masks = self._generator_masks(obs, action_masks)
        if self.action_mask_fn is not None or agent_log_probs is None:
            log_pi = self._log_policy(seen, inputs[1], masks)
        else:
            log_pi = self._combine_log_probs(th.as_tensor(np.asarray(agent_log_probs), dtype=th.float32, device=self.device))
        return Batch(inputs, log_pi, seen, masks)

    def _expert_batch(self, idx: np.ndarray) -> Batch:
        """Demonstration rows ``idx`` as the discriminator reads them, with the current policy's ``log pi`` under the
        masks they were recorded under."""
        demos = self.demos
        inputs = reward_net_inputs(self.agent_layout, self.device, demos.obs[idx], demos.acts[idx], demos.next_obs[idx],
                                   demos.terminals[idx])
        masks = None if self._expert_masks is None else self._expert_masks[idx]
        return Batch(inputs, self._log_policy(inputs[0], inputs[1], masks), masks=masks)

    def _learn_reward(self, rollout: Batch) -> None:
        """With ``separate_reward_net``: :data:`REWARD_NET_UPDATES` AIRL steps of the separate reward net, each on
        :data:`REWARD_NET_BATCH_SIZE` expert rows and as many ``rollout`` rows (with :attr:`reward_negatives`, rows
        of those instead) with :data:`REWARD_NET_UNIFORM_SHARE` of their actions drawn uniformly, every draw from the
        reward net's own stream."""
        if self.reward_discriminator is None:
            return
        rng = self._reward_net_rng
        negatives = rollout if self._reward_negatives is None else self._negatives_batch(
            REWARD_NET_UPDATES * REWARD_NET_BATCH_SIZE, rng)
        pairs = self._batch_pairs(negatives, REWARD_NET_UPDATES, REWARD_NET_BATCH_SIZE, rng)
        for expert, generated in self._with_uniform_negatives(pairs, REWARD_NET_UNIFORM_SHARE, rng):
            self.reward_discriminator.update(expert, generated)

    @property
    def reward_negatives(self) -> JointDemos | None:
        """Transitions the separate reward net takes its negatives from in place of each rollout's, or ``None`` (the
        rollout's). The generator starts from the behaviour-cloning warm start, so its rollouts lie near the
        expert's states, and a reward learned against them alone has never seen where a learner from scratch goes
        first; a random team's transitions (:class:`~sb3_decairl.evaluation.RandomTeam`) show it those states
        (docs/benchmarks.md, "The learned reward"). Read as a rollout: the reward net judges their true states,
        ``log pi`` is the current policies' under their masks. The policies do not read the separate reward net, so
        they are unchanged. Any form :func:`~sb3_decairl.demos.sources.as_joint_demos` takes; not saved.

        :raises ValueError: without the separate reward net, or for transitions of another layout
        """
        return self._reward_negatives

    @reward_negatives.setter
    def reward_negatives(self, transitions: Any) -> None:
        if transitions is None:
            self._reward_negatives, self._negative_masks, self._negative_rows = None, None, None
            return
        if self.reward_discriminator is None:
            raise ValueError(f"reward_negatives are the separate reward net's: {type(self).__name__} with "
                             "separate_reward_net=False has none")
        transitions = as_joint_demos(transitions, self.agent_layout, source="reward_negatives")
        masks = self._masks_of_demos(transitions)
        self._negative_rows = self._usable_rows(transitions, masks)
        self._reward_negatives, self._negative_masks = transitions, masks

    def _negatives_batch(self, n: int, rng: np.random.Generator) -> Batch:
        """``n`` rows drawn from :attr:`reward_negatives` (with replacement), as :meth:`_rollout` reads a rollout."""
        idx = np.sort(self._negative_rows[rng.integers(0, len(self._negative_rows), size=n)])
        pool = self._reward_negatives
        obs = pool.obs[idx]
        inputs = reward_net_inputs(self.agent_layout, self.device, self._true_states(obs), pool.acts[idx],
                                   self._true_states(pool.next_obs[idx]), pool.terminals[idx])
        seen = inputs[0] if self._env_state_rule is None else th.as_tensor(obs, dtype=th.float32, device=self.device)
        masks = None if self._negative_masks is None else self._negative_masks[idx]
        return Batch(inputs, self._log_policy(seen, inputs[1], masks), seen, masks)

    def _discriminator_batches(self, rollout: Batch) -> list[tuple[Batch, Batch]]:
        """The round's batch pairs; with ``uniform_negatives``, a share of each rollout batch's actions drawn uniformly
        and every row's ``log pi`` the log-density of that mixture (:meth:`_with_uniform_negatives`), drawn after the
        rows, from the same stream."""
        pairs = super()._discriminator_batches(rollout)
        return self._with_uniform_negatives(pairs, self.uniform_negatives, self._rng)

    def _with_uniform_negatives(self, pairs: list[tuple[Batch, Batch]], share: float,
                                rng: np.random.Generator) -> list[tuple[Batch, Batch]]:
        """``pairs`` with ``share`` of each rollout batch's actions drawn uniformly from ``rng`` and every row's
        ``log pi`` the log-density of that mixture (:func:`~sb3_decairl.dec_airl.airl.mixture_log_density`);
        ``pairs`` as they are for ``share`` 0."""
        if share == 0.0:
            return pairs
        return [(self._against_mixture(expert, share),
                 self._against_mixture(self._with_uniform_actions(generated, share, rng), share))
                for expert, generated in pairs]

    def _with_uniform_actions(self, batch: Batch, share: float, rng: np.random.Generator) -> Batch:
        """``batch`` with each row's joint action, with probability ``share``, replaced by a uniform draw under its
        masks (both drawn from ``rng``), and ``log pi`` of the replaced rows under the current policies."""
        n = len(batch)
        replace = rng.random(n) < share
        draws = uniform_joint_actions(self.agent_layout, batch.masks, n, 1, rng)[:, 0]
        if not replace.any():
            return batch
        obs, acts, next_obs, terminated = batch.inputs
        acts = acts.clone()
        log_pi = batch.log_pi.clone()
        rows = th.as_tensor(np.flatnonzero(replace), device=acts.device)
        acts[rows] = th.as_tensor(draws[replace], dtype=acts.dtype, device=acts.device)
        policy_obs = obs if batch.policy_obs is None else batch.policy_obs
        masks = None if batch.masks is None else batch.masks[replace]
        log_pi[rows] = self._log_policy(policy_obs[rows], acts[rows], masks)
        return Batch((obs, acts, next_obs, terminated), log_pi, batch.policy_obs, batch.masks)

    def _against_mixture(self, batch: Batch, share: float) -> Batch:
        """``batch`` with ``log pi`` replaced by the log-density of the rollout rows' sampler with a uniform ``share``."""
        log_u = th.as_tensor(uniform_log_density(self.agent_layout, batch.masks, len(batch)), dtype=batch.log_pi.dtype,
                             device=batch.log_pi.device)
        return Batch(batch.inputs, mixture_log_density(batch.log_pi, log_u, share), batch.policy_obs,
                     batch.masks)

    def reward_ranking(self, n_states: int = RANKING_STATES, n_random: int = 10) -> dict[str, float]:
        """How the learned reward ranks the expert's actions now (:func:`~sb3_decairl.evaluation.learned_reward.
        expert_ranking` on ``n_states`` demonstration rows), logged every round as ``reward/expert_ranked_first`` and
        ``reward/expert_above_alternative``. Its draws come from a stream of their own (seeded by the seed and the
        step count), so logging it changes no training draw."""
        rows = self._expert_rows
        seed = [0 if self.seed is None else int(self.seed), int(self.num_timesteps), 7_919]
        rng = np.random.default_rng(seed)
        idx = np.sort(rows[rng.choice(len(rows), size=min(n_states, len(rows)), replace=False)])
        masks = None if self._expert_masks is None else self._expert_masks[idx]
        ranking = expert_ranking(self._team_reward, self.agent_layout, self.demos.obs[idx], self.demos.acts[idx], masks,
                                 n_random, rng)
        return {key: ranking[key] for key in ("expert_ranked_first", "expert_above_alternative")}

    def _team_reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """:meth:`reward` as one score per row, ``[B]``: per-agent rewards (MAAIRL's ``[B, n_agents]``) summed."""
        return np.asarray(self.reward(obs, acts), dtype=np.float64).reshape(len(obs), -1).sum(axis=1)

    @property
    def reward_net(self) -> nn.Module:
        """The learned reward's net (its ``base`` is ``g``): the separate reward net with ``separate_reward_net``,
        else the discriminator's (the generator's rewards come from the discriminator's, :attr:`discriminator`)."""
        separate = getattr(self, "reward_discriminator", None)
        return (self.discriminator if separate is None else separate).net

    def generator_reward(self, f: th.Tensor, log_pi: th.Tensor) -> th.Tensor:
        """The generator's reward from the shaped reward ``f`` and the joint log-prob, per ``gen_reward`` (the
        discriminator's)."""
        return self.discriminator.generator_reward(f, log_pi)

    def discriminator_logits(
        self,
        obs: th.Tensor,
        acts: th.Tensor,
        next_obs: th.Tensor,
        terminated: th.Tensor,
        action_masks: np.ndarray | None = None,
    ) -> th.Tensor:
        """Logit of ``D``: ``f(s, a, s', terminated) - sum_i log pi_i(a_i | s_i)`` (expert is high), with ``f`` the
        learned reward's shaped net (:attr:`reward_net`: the separate reward net with ``separate_reward_net``) and
        ``log pi`` under ``action_masks`` (joint, ``[B, sum_i n_i]``; ``None``: unmasked)."""
        return self.reward_net(obs, acts, next_obs, terminated) - self._log_policy(obs, acts, action_masks)

    def _combine_log_probs(self, agent_log_probs: th.Tensor) -> th.Tensor:
        """The ``log pi`` of the discriminator from per-agent log-probs ``[B, n_agents]`` (the discriminator's: the joint
        one, their sum, for AIRL's)."""
        return self.discriminator.log_pi(agent_log_probs)

    def _log_policy(self, obs: th.Tensor, acts: th.Tensor, masks: np.ndarray | None) -> th.Tensor:
        """``log pi`` of the discriminator (:meth:`_combine_log_probs`) under the current policies and ``masks``,
        on the observations the policy sees (normalized if so); zeros, the policy not evaluated, for a discriminator
        whose logit has no ``log pi`` term (GAIL's)."""
        if not self.discriminator.reads_log_pi:
            return th.zeros(obs.shape[0], device=obs.device)
        policy_obs = obs
        vec_normalize = self.gen_algo.get_vec_normalize_env()
        if vec_normalize is not None and vec_normalize.norm_obs:
            policy_obs = th.as_tensor(vec_normalize.normalize_obs(obs.cpu().numpy()), device=self.device).float()
        with th.no_grad():
            _, log_probs, _ = self.gen_algo.policy.evaluate_actions_per_agent(policy_obs, acts, action_masks=masks)
        return self._combine_log_probs(log_probs)

    # ------------------------------------------------------------------ what the user gets
    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """The learned common reward ``g(s, a)`` for raw global observations and joint actions.

        :param obs: global observations ``[B, global_obs_dim]`` (or one ``[global_obs_dim]``), finite numbers
        :param acts: joint actions ``[B, joint_action_dim]`` (or one): integers in each agent's range for Discrete
            agents (a float such as ``1.7`` or a bool is refused, not truncated), finite numbers for Box agents
        :raises ValueError: naming ``obs`` or ``acts``, for a wrong dtype, shape, range or a NaN
        """
        return learned_reward(self.reward_net, self.agent_layout, self.device, obs, acts)

    def imitation_reward_net(self, shaped: bool = False) -> Any:
        """The learned reward as an imitation ``RewardNet`` (needs imitation), e.g. for ``RewardVecEnvWrapper``:
        ``g(s, a)`` as :meth:`reward` gives it, or with ``shaped=True`` the shaped ``f``. It shares this trainer's
        parameters. See :func:`~sb3_decairl.interop.imitation.make_imitation_reward_net`.

        :param shaped: expose ``f = g + gamma (1 - done) h(s') - h(s)`` instead of ``g``
        """
        return make_imitation_reward_net(self.reward_net, shaped=shaped)

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        """The file's settings: the format, the class, the settings of :attr:`config_class` and the trainer's state
        (seed, warm start done, reward statistics, reward net, agent layout)."""
        return {
            "format": self.file_layout[1],
            "algorithm": type(self).__name__,
            **self.config_class.json_of(self),
            "seed": self.seed,
            "bc_done": self.bc_done,
            "gen_reward_stats": {"mean": float(self._gen_reward_rms.mean), "var": float(self._gen_reward_rms.var),
                                 "count": float(self._gen_reward_rms.count)},
            "reward_net": self.discriminator.net.config(),
            "layout": self.agent_layout.to_dict(),
            **({"separate_reward_net": True} if self.separate_reward_net else {}),
        }

    def _file_contents(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The file :meth:`save` writes (:meth:`~sb3_decairl.trainers.base.DemoTrainer.save`): ``dec_airl.json`` (the trainer's settings, the reward
        net's config, the agent layout, the generator's constructor hyperparameters, spaces and training counters, the
        observation statistics under ``VecNormalize(norm_obs=True)``, and the random states: demo sampling, numpy's and
        Python's global generators), ``generator.pth`` (the generator's policy and optimizer state dicts and torch's CPU
        random state) and ``reward_net.pth`` (the discriminator's reward net and optimizer state dicts; with
        ``separate_reward_net`` the separate reward net's and its optimizer's too, and its stream's state in
        ``dec_airl.json``). A schedule
        is stored by its values (see :func:`~sb3_decairl.dec_ppo.json_state.dec_ppo_to_json`). With the observation
        statistics in it, the file alone is a policy on raw observations (see :meth:`load`)."""
        generator, gen_tensors = dec_ppo_to_json(self.gen_algo)
        stats = self.gen_algo.obs_normalization()
        config = {
            **self._config(),
            "generator": generator,
            "obs_normalization": None if stats is None else stats.to_json(),
            "random_state": {**random_states_to_json(self._rng), **({} if self._reward_net_rng is None else
                             {"reward_net_sampling": json_ready(self._reward_net_rng.bit_generator.state)})},
        }
        return config, {
            _GENERATOR_MEMBER: {**gen_tensors, "torch_rng_state": th.get_rng_state()},
            _NETS_MEMBER: {"reward_net": self.discriminator.net.state_dict(),
                           "disc_optimizer": self.disc_optimizer.state_dict(),
                           **self._separate_reward_net_tensors(), **self._reached_states_tensors()},
        }

    def _separate_reward_net_tensors(self) -> dict[str, Any]:
        """The separate reward net and its optimizer (``separate_reward_net``), keys of ``reward_net.pth``."""
        if self.reward_discriminator is None:
            return {}
        return {"separate_reward_net": self.reward_discriminator.net.state_dict(),
                "separate_reward_optimizer": self.reward_discriminator.optimizer.state_dict()}

    def _reached_states_tensors(self) -> dict[str, th.Tensor]:
        """The demonstrated states the learner has reached, where ``bc_state_weights="visited"`` draws by them."""
        reached = self.reached_demo_states()
        return {} if reached is None else {"bc_reached_states": th.as_tensor(reached)}

    @classmethod
    def _check_file_config(cls, config: dict[str, Any], name: str) -> None:
        """Files of the earlier format (whose generator is SB3's pickled data) and files of a sibling class (an
        MAAIRL's, say) are refused with a message saying what to do instead."""
        if config.get("format") == _LEGACY_FORMAT:
            raise ValueError(
                f"{name!r} is a DecAIRL file of the earlier format ({_LEGACY_FORMAT}), whose generator is "
                "SB3's pickled data (loading it can run code from the file), so DecAIRL.load refuses it. If "
                "you made this file yourself, load it once with DecAIRL.load_legacy_format(path, ...) and "
                "save it again with DecAIRL.save"
            )
        saved = config.get("algorithm", "DecAIRL")
        if config.get("format") in (_FORMAT, cls.file_layout[1], *_family_formats()) and saved != cls.__name__:
            raise ValueError(
                f"{name!r} holds a {saved} trainer, not a {cls.__name__}: load it with {saved}.load "
                "(or sb3_decairl.algorithms.load_trainer, which reads the kind from the file)"
            )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        env: VecEnv | gym.Env | str | None = None,
        demos: JointDemos | str | os.PathLike | Iterable[Any] | Any | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        **kwargs: Any,
    ) -> DecAIRL:
        """Load a trainer written by :meth:`save`, without unpickling anything (:meth:`~sb3_decairl.trainers.base.DemoTrainer.load`).

        The generator is rebuilt from its hyperparameters on ``env``. Files of the earlier format (format 1, whose
        generator is SB3's pickled data) are refused with a message pointing to :meth:`load_legacy_format`.

        Observation statistics in the file (a trainer saved under ``VecNormalize``): loaded without an env, ``predict``
        and ``agent_policy`` act on raw observations with them; with a raw env, the env is wrapped in a
        ``VecNormalize`` holding them (an env that is already a ``VecNormalize`` keeps its own).

        Resuming: the generator's weights, optimizer state and counters (``num_timesteps``, updates, progress),
        the discriminator and its optimizer, the demo-sampling generator and, for a seeded trainer, the global
        random states (torch, numpy, Python) are restored, so two processes that load the same file with the
        same arguments and continue ``learn(n)`` end bit-identical (CPU). The env is not in the file: training
        goes on from a reset env (seeded with the trainer's seed), so it matches an uninterrupted run only when
        that run, too, goes on from a fresh env seeded the same way (the tests check both).

        :param path: the zip
        :param env: env to continue training on (optional for prediction and rewards)
        :param demos: demonstrations to continue training with (optional)
        :param device: torch device
        :param custom_objects: values replacing saved generator hyperparameters (``learning_rate``, ``target_kl``,
            a schedule, ...), as SB3's ``custom_objects``
        :param action_mask_fn: the masks function the trainer was built with, if any
        :param kwargs: further replacements, as for ``DecPPO.load`` (``seed``, ...)
        """
        return super().load(path, env=env, demos=demos, device=device, custom_objects=custom_objects,
                            action_mask_fn=action_mask_fn, **kwargs)

    @classmethod
    def _from_file(
        cls,
        config: dict[str, Any],
        members: dict[str, Any],
        path: os.PathLike[str],
        *,
        env: Any,
        demos: Any,
        device: th.device | str,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None,
        overrides: dict[str, Any],
    ) -> DecAIRL:
        separate = ("separate_reward_net", "separate_reward_optimizer") if config.get("separate_reward_net") else ()
        if separate and "reward_net_sampling" not in config["random_state"]:
            raise ValueError(f"{os.fspath(path)!r}: member {_CONFIG_MEMBER!r}: field 'random_state' has no "
                             "'reward_net_sampling' (the separate reward net's draws), which every file of a trainer "
                             "with separate_reward_net holds")
        check_members_hold(path, members, {_GENERATOR_MEMBER: ("policy", "policy.optimizer", "torch_rng_state"),
                                           _NETS_MEMBER: ("reward_net", "disc_optimizer", *separate)})
        gen_tensors = members[_GENERATOR_MEMBER]
        gen_algo = generator_from_file(config, gen_tensors, env, path, _CONFIG_MEMBER, device, overrides,
                                       cls.generator_class)
        trainer = cls._from_config(config, members[_NETS_MEMBER], gen_algo, demos, device, action_mask_fn)
        restore_random_states(trainer._rng, config["random_state"], gen_tensors["torch_rng_state"],
                              seeded=gen_algo.seed is not None)
        if trainer._reward_net_rng is not None:
            trainer._reward_net_rng.bit_generator.state = config["random_state"]["reward_net_sampling"]
        return trainer

    @classmethod
    def _from_config(
        cls,
        config: dict[str, Any],
        nets: dict[str, Any],
        gen_algo: DecPPO,
        demos: Any,
        device: th.device | str,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None,
    ) -> DecAIRL:
        """The trainer around a loaded generator, with the reward net and discriminator optimizer of ``nets``."""
        agent_layout = AgentLayout.from_dict(config["layout"])
        # the net's configuration as its config() wrote it (the schema of the file's format checked its keys)
        reward_net = cls._build_reward_net(agent_layout, **config["reward_net"])
        reward_net.load_state_dict(nets["reward_net"])
        trainer = cls(
            None,
            demos,
            gen_algo=gen_algo,
            reward_net=reward_net,
            seed=config["seed"],
            action_mask_fn=action_mask_fn,
            device=device,
            separate_reward_net=bool(config.get("separate_reward_net", False)),
            **cls.config_class.kwargs_of_file(config),  # with the defaults of files that predate a setting
        )
        stats = config.get("gen_reward_stats")
        if stats is not None:
            trainer._gen_reward_rms.mean = float(stats["mean"])
            trainer._gen_reward_rms.var = float(stats["var"])
            trainer._gen_reward_rms.count = float(stats["count"])
        trainer.bc_done = bool(config.get("bc_done", False))
        trainer.restore_reached_demo_states(_reached_states_of(nets, agent_layout))
        load_optimizer_state(trainer.disc_optimizer, nets["disc_optimizer"])
        if trainer.reward_discriminator is not None:  # the file's keys checked by _from_file
            trainer.reward_discriminator.net.load_state_dict(nets["separate_reward_net"])
            load_optimizer_state(trainer.reward_discriminator.optimizer, nets["separate_reward_optimizer"])
        return trainer

    @classmethod
    def load_legacy_format(
        cls,
        path: str | os.PathLike[str],
        env: VecEnv | gym.Env | str | None = None,
        demos: JointDemos | str | os.PathLike | Iterable[Any] | Any | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        **kwargs: Any,
    ) -> DecAIRL:
        """Load a file of the earlier DecAIRL format (format 1), to save it again in the current one.

        **This unpickles**: the generator of format 1 is SB3's zip, whose ``data`` SB3 reads with cloudpickle, so
        a crafted file runs code. Use it only on files you made yourself, then :meth:`save` the trainer and use
        :meth:`load` from then on. The arguments are those of :meth:`load` (``custom_objects`` and ``kwargs`` go
        to ``DecPPO.load``).
        """
        path = model_load_path(path, "DecAIRL")
        try:
            with zipfile.ZipFile(check_regular_file(path, "DecAIRL file")) as archive:
                config = read_json_member(archive, _CONFIG_MEMBER, str(path))
                if not isinstance(config, dict) or config.get("format") != _LEGACY_FORMAT:
                    raise ValueError(f"{str(path)!r} is not a DecAIRL file of format {_LEGACY_FORMAT!r}")
                gen_bytes = archive.read(_LEGACY_GENERATOR_MEMBER)
                nets = read_tensor_member(archive, _NETS_MEMBER, str(path))
        except (zipfile.BadZipFile, KeyError) as error:
            raise ValueError(f"{str(path)!r} is not a DecAIRL file of format {_LEGACY_FORMAT!r}: {error}") from error
        if isinstance(env, str) or (env is not None and not isinstance(env, VecEnv)):
            env = as_vec_env(env, 1, None)
        gen_algo = cls.generator_class.load(io.BytesIO(gen_bytes), env=env, device=device, custom_objects=custom_objects, **kwargs)
        return cls._from_config(config, nets, gen_algo, demos, device, action_mask_fn)


class ActorWarmup(BaseCallback):
    """The actors fixed (``requires_grad=False``: the generator's Adam skips them) for the updates of rounds collected
    within the trainer's first ``actor_warmup_steps`` env steps, at ``warmup_learning_rate`` when set.

    :param trainer: the DecAIRL trainer
    """

    def __init__(self, trainer: DecAIRL) -> None:
        super().__init__()
        self.trainer = trainer
        self._schedule = trainer.gen_algo.lr_schedule
        self.frozen = False

    def _set(self, frozen: bool) -> None:
        for param in self.trainer.actor_parameters():
            param.requires_grad_(not frozen)
        rate = self.trainer.warmup_learning_rate
        if rate is not None:
            self.trainer.gen_algo.lr_schedule = (lambda _: rate) if frozen else self._schedule
        self.frozen = frozen

    def _on_training_start(self) -> None:
        self._schedule = self.trainer.gen_algo.lr_schedule

    def _on_rollout_end(self) -> None:  # the update that follows uses this setting
        self._set(self.trainer.num_timesteps <= self.trainer.actor_warmup_steps)

    def _on_training_end(self) -> None:
        self._set(False)

    def _on_step(self) -> bool:
        return True

