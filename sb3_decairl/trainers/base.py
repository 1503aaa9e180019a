"""What every trainer of the package shares: demonstrations, the generator it trains through, the SB3 face, the BC
warm start and one file (docs/design.md, "Trainers").

A trainer learns from team demonstrations around an SB3 algorithm, its generator (DecPPO or a subclass; SB3's PPO
for :class:`~sb3_decairl.baselines.SuperSuitPPO`). The base holds:

- the demonstrations, checked against the agent layout, with the joint action masks they were recorded under and
  the rows usable under those masks;
- the env's rules (its action masks as a function of the state, and for envs with a perception model the true
  state behind an observation and what an agent perceives of a state);
- ``learn``, which runs the generator's own ``learn`` with the trainer's round in the generator's reward hook
  (:meth:`DemoTrainer._relabel`) and the behaviour-cloning term, where set, handed to the generator as a loss term
  (:meth:`DemoTrainer.bc_loss`), so callbacks (which see the trainer), progress bars, loggers and ``VecNormalize``
  behave as in SB3;
- the SB3 face (``predict``, ``policy``, ``agent_policy``, ``num_timesteps``, ``logger``, ``env``, ``set_env``);
- the behaviour-cloning warm start of DecPPO's actors;
- ``save``/``load`` through :mod:`sb3_decairl.persistence` (one reader, one writer, one path rule).

A subclass builds its generator and its discriminator, gives its round (:meth:`_relabel`) and what its file holds
(:meth:`_file_contents`, :meth:`_from_file`). The adversarial trainers (DecAIRL, MA-AIRL, DecGAIL, SuperSuitPPO) are
:class:`~sb3_decairl.trainers.adversarial.AdversarialTrainer` subclasses, whose round is written out there as the
paper's Algorithm 1.
"""

from __future__ import annotations

import os
import warnings
import zipfile
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.utils import get_device, set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.demos.sources import as_joint_demos
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.env_rules import PerceptionRule, TrueStateRule
from sb3_decairl.common.joint_env import action_mask_rule, as_vec_env, env_rule, vec_env_mask_getter
from sb3_decairl.persistence.archive import loading_from, model_load_path, read_model_file, write_model_file
from sb3_decairl.common.obs_normalization import ObsNormalization
from sb3_decairl.common.validation import check_int
from sb3_decairl.persistence.reading import open_regular_file
from sb3_decairl.persistence.tensors import check_state_dicts
from sb3_decairl.dec_ppo.json_state import dec_ppo_from_json
from sb3_decairl.common.bc_row_weights import BCRowWeights
from sb3_decairl.trainers.bc_loss import BCLoss
from sb3_decairl.trainers.callbacks import for_trainer
from sb3_decairl.trainers.sb3_face import WrapsSB3Algorithm

#: Transitions per round (rollout) when ``n_steps`` is not given: ``n_steps = ceil(DEFAULT_ROLLOUT_SIZE / n_envs)``,
#: so a single env and 32 copies run the same number of rounds for the same budget.
DEFAULT_ROLLOUT_SIZE = 4096

#: one file layout: (JSON member, format string, tensor members)
FileLayout = tuple[str, str, tuple[str, ...]]


def generator_kwargs(defaults: dict[str, Any], given: dict[str, Any], n_envs: int) -> dict[str, Any]:
    """A generator's arguments: ``given`` over ``defaults``, ``n_steps`` from :data:`DEFAULT_ROLLOUT_SIZE` when not
    given, and the batch no larger than a rollout (SB3 warns about a batch larger than the rollout otherwise)."""
    kwargs = {**defaults, **given}
    kwargs.setdefault("n_steps", -(-DEFAULT_ROLLOUT_SIZE // n_envs))
    kwargs["batch_size"] = min(check_int("batch_size", kwargs["batch_size"], 1), check_int("n_steps", kwargs["n_steps"], 1) * n_envs)
    return kwargs


def build_vec_env(
    env: Any, n_envs: int, seed: int | None, env_kwargs: dict[str, Any] | None = None, normalize_obs: bool = False,
    vec_env: str | None = None, n_workers: int | None = None,
) -> VecEnv:
    """The generator's VecEnv from what a user hands a trainer (seeding everything first when ``seed`` is given).

    :param env: an id, a gymnasium env, a PettingZoo ``ParallelEnv`` or a VecEnv (see :func:`as_vec_env`)
    :param n_envs: copies when ``env`` is an id
    :param seed: global seed, set before the env is built
    :param env_kwargs: the env's constructor arguments when ``env`` is an id
    :param normalize_obs: wrap in ``VecNormalize`` (observations only: the trainers relabel the rewards)
    :param vec_env: where the copies run when ``env`` is an id: ``None`` (the id's batched VecEnv, else this
        process), ``"dummy"`` (this process) or ``"subproc"`` (``n_workers`` worker processes, see
        :func:`~sb3_decairl.common.joint_env.make_joint_vec_env`)
    :param n_workers: worker processes with ``vec_env="subproc"``
    """
    if env is None:
        raise ValueError("an env is needed when no generator is given")
    if seed is not None:
        set_random_seed(seed)
    venv = as_vec_env(env, n_envs, seed, env_kwargs, vec_env=vec_env, n_workers=n_workers)
    if normalize_obs and not isinstance(venv, VecNormalize):
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
    return venv


def dec_ppo_generator(
    algo_class: type,
    gen_algo: Any,
    policy: str | type,
    env: Any,
    *,
    n_envs: int,
    env_kwargs: dict[str, Any] | None,
    seed: int | None,
    normalize_obs: bool,
    policy_kwargs: dict[str, Any],
    gen_kwargs: dict[str, Any],
    default_gen_kwargs: dict[str, Any],
    verbose: int,
    tensorboard_log: str | None,
    device: th.device | str,
    vec_env: str | None = None,
    n_workers: int | None = None,
) -> Any:
    """The generator a trainer was handed (``gen_algo``, checked to be an ``algo_class``), or a new ``algo_class`` on
    :func:`build_vec_env`'s env with ``policy_kwargs`` and the user's ``gen_kwargs`` over ``default_gen_kwargs``
    (``n_steps`` and the batch size from :func:`generator_kwargs`); ``vec_env`` and ``n_workers`` as for
    :func:`build_vec_env`.

    :raises TypeError: for generator arguments given with a ready ``gen_algo``, or a ``gen_algo`` of another class
    """
    if gen_algo is None:
        venv = build_vec_env(env, n_envs, seed, env_kwargs, normalize_obs, vec_env=vec_env, n_workers=n_workers)
        gen_algo = algo_class(policy, venv, policy_kwargs=policy_kwargs, seed=seed, verbose=verbose,
                              tensorboard_log=tensorboard_log, device=device,
                              **generator_kwargs(default_gen_kwargs, gen_kwargs, venv.num_envs))
    elif gen_kwargs or env_kwargs or vec_env is not None or n_workers is not None:
        building = sorted(gen_kwargs) + [name for name, value in (("env_kwargs", env_kwargs), ("vec_env", vec_env),
                                                                  ("n_workers", n_workers)) if value]
        raise TypeError(f"{building} are for building a generator; gen_algo was given")
    if not isinstance(gen_algo, algo_class):
        raise TypeError(f"gen_algo must be a {algo_class.__name__}, got {type(gen_algo).__name__}")
    return gen_algo


class DemoTrainer(WrapsSB3Algorithm):
    """Base of the trainers: a generator trained on team demonstrations (see the module docstring).

    Subclasses set :attr:`file_layout`, build their generator and call :meth:`_attach` at the end of ``__init__``.
    """

    #: the file's JSON member, format and tensor members
    file_layout: ClassVar[FileLayout]
    #: layouts of files earlier versions wrote, still read (:meth:`load` picks by the JSON member present)
    earlier_file_layouts: ClassVar[tuple[FileLayout, ...]] = ()

    gen_algo: Any
    #: the agent layout of the demonstrations, the metrics and the discriminator (the raw one)
    agent_layout: AgentLayout
    #: the earlier name of :attr:`agent_layout` (deprecated, read-only)
    layout = renamed_attribute("layout", "agent_layout")
    seed: int | None
    #: behaviour-cloning settings, where a trainer has none of its own (its config sets them, see :meth:`_start_bc`)
    bc_epochs = 0
    bc_batch_size = 256
    bc_lr = 1e-3
    bc_coef = 0.0
    bc_state_weights = "uniform"
    #: reached demonstration states waiting for the row weights to be built (from a file, or earlier demonstrations)
    _bc_reached_pending: np.ndarray | None = None

    # ------------------------------------------------------------------ construction
    def _start_bc(self) -> None:
        """The behaviour-cloning state of a new trainer, whose config has checked and set its settings (``bc_epochs``:
        passes over the demonstrations before the first round; ``bc_batch_size``: rows per step of the warm start and
        per draw of :meth:`bc_term`; ``bc_lr``: the actors' Adam learning rate; ``bc_coef``: the weight of
        :meth:`bc_term`; ``bc_state_weights``: how it draws its rows, see :meth:`bc_row_probabilities`)."""
        #: whether the behaviour-cloning warm start has run (it runs once, before the first round)
        self.bc_done = False
        #: mean behaviour-cloning loss (negative joint log-likelihood per row) of each epoch of the last warm start
        self.bc_losses: list[float] = []

    def _attach(
        self,
        gen_algo: Any,
        agent_layout: AgentLayout,
        demos: Any,
        device: th.device | str = "auto",
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        """Take the generator, read the env's rules, set the demonstrations and put the round in the reward hook.

        :param gen_algo: the generator
        :param agent_layout: the agent layout of the demonstrations, the metrics and the discriminator (the raw one)
        :param demos: demonstrations in any form :func:`as_joint_demos` takes, or ``None``
        :param device: torch device (``"auto"``: the generator's)
        :param action_mask_fn: override of the expert rows' masks (global obs -> joint masks)
        """
        self.gen_algo = gen_algo
        self.agent_layout = agent_layout
        self.device = gen_algo.device if device == "auto" else get_device(device)
        self.action_mask_fn = action_mask_fn
        self._read_env_rules()
        self._demos: JointDemos | None = None
        self._expert_masks: np.ndarray | None = None
        self._expert_rows: np.ndarray | None = None
        self.demos = None if demos is None else as_joint_demos(demos, agent_layout)
        if hasattr(gen_algo, "reward_fn"):  # DecPPO's batched reward hook
            gen_algo.reward_fn = self._relabel

    def _raw_env(self) -> VecEnv | None:
        """The env whose observations are the raw joint states (Co-GAIL's generator sees them with its code)."""
        return self.gen_algo.env

    def _read_env_rules(self) -> None:
        """The env's action-mask rule and, where agents perceive each other imperfectly (the feeding robot's
        perception model), its ``true_state_rule`` and ``perception_rule`` (:mod:`sb3_decairl.common.env_rules`; a
        rule of the wrong shape is a ``TypeError`` here): the discriminator judges the true state behind each
        rollout observation, as the demonstrations hold it, and the BC warm start fits the actors on perceived
        demonstration states."""
        env = self._raw_env()
        self._env_mask_rule = None if env is None else action_mask_rule(env)
        self._env_state_rule = None if env is None else env_rule(env, TrueStateRule)
        self._env_perception_rule = None if env is None else env_rule(env, PerceptionRule)

    # ------------------------------------------------------------------ demonstrations
    @property
    def demos(self) -> JointDemos | None:
        """The expert demonstrations the trainer learns from."""
        return self._demos

    @demos.setter
    def demos(self, demos: JointDemos | None) -> None:
        if demos is not None:
            if not isinstance(demos, JointDemos):
                raise TypeError(f"demos must be JointDemos or None, got {type(demos).__name__}; see as_joint_demos")
            demos.check_layout(self.agent_layout, source="demos")
        self._demos = demos
        self._expert_masks = None if demos is None else self._masks_of_demos(demos)
        self._expert_rows = None if demos is None else self._usable_rows(demos, self._expert_masks)
        # the reached states carry over to new demonstrations (and come from a file before any are set)
        old = getattr(self, "_bc_weights", None)
        if old is not None:
            self._bc_reached_pending = old.visited_states()
        self._bc_weights: BCRowWeights | None = None  # built on first use for these demonstrations
        self._demos_changed()

    def _demos_changed(self) -> None:
        """Called after the demonstrations are set (a subclass keeps tensors of them)."""

    def _usable_rows(self, demos: JointDemos, masks: np.ndarray | None) -> np.ndarray:
        """Rows whose demonstrated action is valid under its mask (all rows without masks).

        A row whose action the mask forbids (a recogniser's label error, say) cannot come from the masked
        policy: its ``log pi`` would be ``-inf``. Such rows are left out of the expert batches, with a warning
        that counts them.
        """
        if masks is None:
            return np.arange(len(demos))
        valid = self.agent_layout.actions_allowed(masks, demos.acts).all(axis=1)
        if not valid.any():
            raise ValueError("every demonstrated action is invalid under the action masks of its state")
        if not valid.all():
            warnings.warn(
                f"{int((~valid).sum())} of {len(demos)} demonstration rows take an action that the action mask of "
                "their state forbids; they are left out of the discriminator's expert batches",
                stacklevel=4,
            )
        return np.flatnonzero(valid)

    def _masks_of_demos(self, demos: JointDemos) -> np.ndarray | None:
        """The joint masks the demonstrator acted under (``None``: unmasked), checked against its actions."""
        if self.action_mask_fn is not None:
            return np.asarray(self.action_mask_fn(demos.obs), dtype=bool)
        if demos.action_masks is not None:
            return demos.action_masks
        if self._env_mask_rule is not None:
            masks = np.asarray(self._env_mask_rule(demos.obs), dtype=bool)
            width = int(sum(self.agent_layout.action_dims))
            if masks.shape != (len(demos), width):
                raise ValueError(f"the env's action_mask_rule returned shape {masks.shape}, expected {(len(demos), width)}")
            return masks
        env = self._raw_env()
        if env is not None and vec_env_mask_getter(env, self.agent_layout) is not None:
            raise ValueError(
                "the env masks invalid actions but the demonstrations have no action_masks and the env no "
                "action_mask_rule, so log pi of the expert's actions cannot be the masked policy's: record the "
                "demonstrations with JointDemos.record (it stores the masks) or pass action_mask_fn"
            )
        return None

    def _generator_masks(self, obs: np.ndarray, rollout_masks: np.ndarray | None) -> np.ndarray | None:
        """The masks of generator samples: the override, else the rollout's, else the env's rule (else none)."""
        if self.action_mask_fn is not None:
            return np.asarray(self.action_mask_fn(obs), dtype=bool)
        if rollout_masks is not None:
            return np.asarray(rollout_masks, dtype=bool)
        if self._env_mask_rule is not None:
            return np.asarray(self._env_mask_rule(obs), dtype=bool)
        return None

    def _true_states(self, obs: np.ndarray) -> np.ndarray:
        """The true joint states behind observations (they are the observations without a perception model)."""
        return obs if self._env_state_rule is None else np.asarray(self._env_state_rule(obs), dtype=np.float32)

    # ------------------------------------------------------------------ the rounds
    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int | None = 1,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> DemoTrainer:
        """Train for ``total_timesteps`` joint env steps: the BC warm start once when asked for, then rounds of one
        generator rollout each, the trainer's round (:meth:`_relabel`) between the rollout and the update, and the
        behaviour-cloning term (:meth:`bc_loss`, with ``bc_coef > 0``) in every minibatch loss of the update.

        :param total_timesteps: joint env steps to collect in total
        :param callback: SB3 callback(s), called by the generator as in any SB3 ``learn``, with this trainer as
            their ``model`` (so ``CheckpointCallback`` saves the whole trainer; see :mod:`sb3_decairl.trainers.callbacks`)
        :param log_interval: log every this many rounds
        :param tb_log_name: tensorboard run name (default: the trainer's class name)
        :param reset_num_timesteps: start the step count from zero
        :param progress_bar: show a progress bar (tqdm/rich)
        """
        name = type(self).__name__
        if self.demos is None:
            raise ValueError(f"this {name} has no demonstrations; pass demos= to {name}.load or set trainer.demos")
        self._before_rounds()
        if self.bc_epochs > 0 and not self.bc_done:
            self.pretrain_bc()
        if hasattr(self.gen_algo, "aux_loss_fn"):  # DecPPO's minibatch-loss hook: the behaviour-cloning term, if any
            self.gen_algo.aux_loss_fn = self.bc_loss()
        self.gen_algo.learn(
            self._generator_steps(total_timesteps),
            callback=self._round_callbacks(for_trainer(self, callback)),
            log_interval=log_interval,
            tb_log_name=name if tb_log_name is None else tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
        return self

    def _before_rounds(self) -> None:
        """Called by :meth:`learn` before the warm start and the first round."""

    def _generator_steps(self, total_timesteps: int) -> int:
        """The generator's step count for ``total_timesteps`` joint env steps (the same for a joint generator)."""
        return int(total_timesteps)

    def _round_callbacks(self, user: BaseCallback | None) -> BaseCallback | None:
        """The callbacks of the generator's ``learn``: the user's (already made to see the trainer) and the trainer's
        own."""
        return user

    def _relabel(self, *args: Any, **kwargs: Any) -> Any:
        """The trainer's round, in the generator's reward hook: discriminator updates on the rollout, then the
        generator's rewards for it. Every trainer that collects rollouts gives its own (the adversarial trainers'
        reads the rollout and runs :meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`)."""
        raise NotImplementedError(f"{type(self).__name__} has no round of its own")

    # ------------------------------------------------------------------ behaviour cloning
    def actor_parameters(self) -> list[th.nn.Parameter]:
        """The parameters of the agents' actors (hidden layers, action heads, log-stds), without the critic's."""
        policy = self.gen_algo.policy
        params = [*policy.mlp_extractor.actor_nets.parameters(), *policy.action_nets.parameters()]
        params += list(policy.log_stds.parameters())
        return params

    def _bc_demo_obs(self) -> np.ndarray:
        """The demonstration states as the actors read them, before the perception model and normalization."""
        return self.demos.obs

    def _perceived_demo_obs(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """With a perception model, what the actors would perceive of these demonstration states (drawn anew at each
        call), so that behaviour cloning does not lean on perceived quantities that deployment perturbs."""
        return obs if self._env_perception_rule is None else self._env_perception_rule(obs, rng)

    def _actor_inputs(self, obs: np.ndarray, rng: np.random.Generator | None) -> th.Tensor:
        """Demonstration states as the actors read them: perceived (unless ``rng`` is ``None``: already perceived),
        then normalized with the generator's ``VecNormalize`` statistics where it normalizes observations."""
        if rng is not None:
            obs = self._perceived_demo_obs(obs, rng)
        vec_normalize = self.gen_algo.get_vec_normalize_env()
        if vec_normalize is not None and vec_normalize.norm_obs:
            obs = vec_normalize.normalize_obs(obs)
        return th.as_tensor(np.asarray(obs), dtype=th.float32, device=self.device)

    def _demo_actions_tensor(self, acts: np.ndarray) -> th.Tensor:
        return th.as_tensor(np.asarray(acts), dtype=th.long if self.agent_layout.is_discrete else th.float32, device=self.device)

    def bc_loss(self) -> BCLoss | None:
        """The behaviour-cloning term :meth:`learn` hands to the generator (``None`` without it, ``bc_coef=0``).

        A :class:`~sb3_decairl.trainers.bc_loss.BCLoss` of weight ``bc_coef`` whose draws are :meth:`_bc_batch`'s:
        DecPPO adds a fresh draw of it to every minibatch loss (its ``aux_loss_fn``), so that the actors keep the
        demonstrated actions while the learned reward shapes the rest (BC-regularized adversarial imitation, as in
        DAPG and GAIL+BC).
        """
        return BCLoss(self.bc_coef, self.gen_algo, self._bc_batch) if self.bc_coef > 0 else None

    def bc_term(self) -> th.Tensor:
        """``bc_coef`` times the behaviour-cloning loss of ``bc_batch_size`` demonstration rows drawn at random: one
        call of the term :meth:`bc_loss` hands to the generator.

        The loss is :meth:`pretrain_bc`'s (``-sum_i log pi_i(a_i | s_i)`` per row, under the rows' action masks, on
        the states as the actors perceive them). Rows are drawn from the trainer's demo-sampling stream (saved with
        the trainer, so a resumed run draws as an uninterrupted one); each actor still reads only its agent's slice.
        """
        return BCLoss(self.bc_coef, self.gen_algo, self._bc_batch)()

    def _bc_batch(self) -> tuple[th.Tensor, th.Tensor, np.ndarray | None]:
        """``bc_batch_size`` demonstration rows for the behaviour-cloning term (drawn as ``bc_state_weights`` says,
        from the demo-sampling stream): the states as the actors perceive them, the demonstrated actions, the masks."""
        rows = self._expert_rows
        weights = self._bc_row_weights()
        if weights is None:
            idx = rows[self._rng.integers(len(rows), size=self.bc_batch_size)]
        else:
            idx = rows[weights.draw(self._rng, self.bc_batch_size)]
        obs = self._actor_inputs(self._bc_demo_obs()[idx], self._rng)
        masks = None if self._expert_masks is None else self._expert_masks[idx]
        return obs, self._demo_actions_tensor(self.demos.acts[idx]), masks

    def bc_row_probabilities(self) -> np.ndarray | None:
        """The probability of each usable demonstration row in a draw of :meth:`bc_term` (``None``: uniform).

        Per ``bc_state_weights`` (:mod:`sb3_decairl.common.bc_row_weights`): ``"uniform"``; ``"balanced"``, a
        row's probability ``1 / (number of distinct states * copies of its state)``, so every distinct demonstrated
        state is drawn equally often; ``"visited"``, the same over the demonstrated states the learner has reached
        in its rollouts (:meth:`note_reached_states`), a row at a state it has not reached weighing as an average row
        of the reached ones. Where no state repeats, or the weights are within
        :data:`~sb3_decairl.common.bc_row_weights.NEGLIGIBLE_REWEIGHTING` of uniform, draws are uniform (and the
        same draws as ``"uniform"``).
        """
        weights = self._bc_row_weights()
        return None if weights is None else weights.probabilities()

    def _bc_row_weights(self) -> BCRowWeights | None:
        # without the term (bc_coef=0) nothing is drawn: no weights to build, no reached states to track or save
        if self.bc_state_weights == "uniform" or self.bc_coef == 0 or self._expert_rows is None:
            return None
        if self._bc_weights is None:
            states = np.asarray(self._bc_demo_obs())[self._expert_rows]
            self._bc_weights = BCRowWeights(self.bc_state_weights, states)
            if self._bc_reached_pending is not None:
                self._bc_weights.note_visited(self._bc_reached_pending)
                self._bc_reached_pending = None
        return self._bc_weights

    def note_reached_states(self, states: np.ndarray) -> None:
        """Mark the demonstrated states among a rollout's true joint states as reached by the learner (what
        ``bc_state_weights="visited"`` balances over; nothing in the other modes). The trainer's round calls it.

        :param states: the rollout's true joint states, one row each
        """
        weights = self._bc_row_weights()
        if weights is not None:
            weights.note_visited(states)

    def reached_demo_states(self) -> np.ndarray | None:
        """The demonstrated states the learner has reached (``bc_state_weights="visited"``), for the trainer's file;
        ``None`` in the other modes or where no demonstrated state repeats."""
        if self.bc_state_weights != "visited":
            return None
        weights = self._bc_row_weights()
        if weights is None or not weights.tracks_visits:
            return self._bc_reached_pending
        return weights.visited_states()

    def restore_reached_demo_states(self, states: np.ndarray | None) -> None:
        """Take back the reached states a file kept (:meth:`reached_demo_states`), so that a resumed run draws as an
        uninterrupted one."""
        if states is None:
            return
        self._bc_reached_pending = np.asarray(states, dtype=np.float32)
        if self._bc_weights is not None:
            self._bc_weights.note_visited(self._bc_reached_pending)
            self._bc_reached_pending = None

    def pretrain_bc(
        self, n_epochs: int | None = None, on_epoch: Callable[[int, float], bool] | None = None
    ) -> list[float]:
        """Behaviour-cloning warm start: maximize each agent's log-likelihood of its demonstrated actions.

        Loss per row: ``-sum_i log pi_i(a_i | s_i)`` from ``policy.evaluate_actions_per_agent`` (the Gaussian
        log-prob of Box agents, the categorical of Discrete agents under the demonstrations' action masks), on
        the observations the policy sees: under a ``VecNormalize`` that normalizes observations and is training,
        the demonstration states are first added to its running statistics, then normalized with them.
        Only :meth:`actor_parameters` are stepped, with their own Adam optimizer; the critic, the discriminator and
        the generator's optimizer state are untouched. Rows whose action the mask forbids are left out. Seeded by
        ``seed``.

        :param n_epochs: passes over the demonstrations (default ``bc_epochs``)
        :param on_epoch: called after each epoch with its index and mean loss; returning ``False`` stops
        :return: the mean loss of each epoch (also in ``bc_losses``; logged as ``bc/loss`` once a logger is set)
        """
        if self.demos is None:
            raise ValueError("pretrain_bc needs demonstrations; pass demos= or set trainer.demos")
        n_epochs = self.bc_epochs if n_epochs is None else int(n_epochs)
        if n_epochs < 0:
            raise ValueError(f"n_epochs must be >= 0, got {n_epochs}")
        policy = self.gen_algo.policy
        params = self.actor_parameters()
        optimizer = th.optim.Adam(params, lr=self.bc_lr)
        # a stream of its own (the prime keeps it apart from the streams seeded by `seed` itself)
        rng = np.random.default_rng(None if self.seed is None else self.seed + 104_729)
        rows = self._expert_rows
        demo_obs = self._bc_demo_obs()
        vec_normalize = self.gen_algo.get_vec_normalize_env()
        normalizes = vec_normalize is not None and vec_normalize.norm_obs

        def policy_inputs(update_statistics: bool) -> th.Tensor:
            if normalizes and update_statistics and vec_normalize.training:
                # the demonstration states enter the running statistics first, so that the scaling the actors
                # are fitted under is (close to) the one they act under in the rounds that follow
                perceived = self._perceived_demo_obs(demo_obs, rng)
                vec_normalize.obs_rms.update(np.asarray(perceived, dtype=np.float64)[rows])
                return self._actor_inputs(perceived, None)
            return self._actor_inputs(demo_obs, rng)

        obs_t = policy_inputs(update_statistics=True)
        acts_t = self._demo_actions_tensor(self.demos.acts)
        masks = self._expert_masks
        policy.set_training_mode(True)
        losses: list[float] = []
        for epoch in range(n_epochs):
            if epoch > 0 and self._env_perception_rule is not None:
                obs_t = policy_inputs(update_statistics=False)
            order = rows[rng.permutation(len(rows))]
            total, count = 0.0, 0
            for start in range(0, len(order), self.bc_batch_size):
                idx = order[start : start + self.bc_batch_size]
                idx_t = th.as_tensor(idx, device=self.device)
                _, log_probs, _ = policy.evaluate_actions_per_agent(
                    obs_t[idx_t], acts_t[idx_t], None if masks is None else masks[idx]
                )
                loss = -log_probs.sum(dim=1).mean()
                policy.zero_grad(set_to_none=True)
                loss.backward()
                th.nn.utils.clip_grad_norm_(params, self.gen_algo.max_grad_norm)
                optimizer.step()
                total += loss.item() * len(idx)
                count += len(idx)
            losses.append(total / max(count, 1))
            if on_epoch is not None and on_epoch(len(losses) - 1, losses[-1]) is False:
                break
        policy.zero_grad(set_to_none=True)
        policy.set_training_mode(False)
        self.bc_losses = losses
        self.bc_done = True
        if losses and getattr(self.gen_algo, "_logger", None) is not None:
            self.gen_algo.logger.record("bc/loss", losses[-1])
        return losses

    # ------------------------------------------------------------------ what the user gets
    @property
    def policy(self):  # noqa: ANN201 - the generator's policy class
        """The generator's joint policy (actors + centralized critic for DecPPO)."""
        return self.gen_algo.policy

    @property
    def policies(self) -> dict[str, Any]:
        """The learned vector of decentralized policies, one per agent (:meth:`agent_policy`)."""
        return {agent: self.agent_policy(agent) for agent in self.agent_layout.agents}

    def agent_policy(self, name: str) -> Any:
        """One agent's learned policy on its local observation (what a robot deploys)."""
        return self.gen_algo.agent_policy(name)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        **kwargs: Any,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint actions of the learned policies (SB3's ``predict``)."""
        return self.gen_algo.predict(observation, state, episode_start, deterministic, **kwargs)

    @property
    def num_timesteps(self) -> int:
        """Joint env steps collected so far."""
        return self.gen_algo.num_timesteps

    @property
    def sb3_algorithm(self) -> Any:
        """The generator (logger, env and ``VecNormalize`` are its own; see :class:`WrapsSB3Algorithm`)."""
        return self.gen_algo

    def set_env(self, env: VecEnv, force_reset: bool = True) -> None:
        """Train on another (compatible) env; a trainer loaded with observation statistics (and no env) wraps a raw env
        in a ``VecNormalize`` holding them."""
        stats = self.gen_algo.file_obs_normalization
        if stats is not None and not isinstance(env, VecNormalize):
            env = stats.wrap(env)
        self.gen_algo.file_obs_normalization = None
        self.gen_algo.set_env(env, force_reset=force_reset)
        self._read_env_rules()
        self.demos = self.demos

    # ------------------------------------------------------------------ persistence
    def _file_contents(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """What the file holds: the JSON settings (with ``format``) and the tensor members' contents."""
        raise NotImplementedError

    def save(self, path: str | os.PathLike[str]) -> None:
        """Save the trainer to one zip, written atomically, in a format :meth:`load` reads without unpickling anything:
        a JSON member of settings and ``.pth`` members of tensors and plain containers only (read back with
        ``torch.load(weights_only=True)``). Demonstrations, the env and ``action_mask_fn`` are not stored; pass them
        again to :meth:`load`.

        :param path: the file (``.zip`` is appended only when the name has no suffix, as SB3 does); its folder is
            created
        """
        config, tensors = self._file_contents()
        write_model_file(path, self.file_layout[0], config, tensors)

    @classmethod
    def _check_file_config(cls, config: dict[str, Any], name: str) -> None:
        """Refuse, with a message of its own, a file that is not this class's (before the format is compared)."""

    @classmethod
    def _file_layout_of(cls, path: str | os.PathLike[str]) -> FileLayout:
        """The layout of the file at ``path``: the current one, or an earlier one whose JSON member it holds."""
        if not cls.earlier_file_layouts:
            return cls.file_layout
        try:
            with open_regular_file(model_load_path(path, cls.__name__), f"{cls.__name__} file") as stream:
                names = set(zipfile.ZipFile(stream).namelist())
        except zipfile.BadZipFile:
            return cls.file_layout  # the reader gives the message
        for file_layout in (cls.file_layout, *cls.earlier_file_layouts):
            if file_layout[0] in names:
                return file_layout
        return cls.file_layout

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        env: Any = None,
        demos: Any = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        **kwargs: Any,
    ) -> DemoTrainer:
        """Load a trainer written by :meth:`save`, without unpickling anything.

        The settings are read as JSON (checked against the class's schema), the tensors with
        ``torch.load(weights_only=True)``; whatever in the file is not what ``save`` writes is a ``ValueError``
        naming the file and the member, before anything is built from it.

        :param path: the zip (or the name without ``.zip``)
        :param env: env to continue training on (optional for prediction and rewards)
        :param demos: demonstrations to continue training with (optional)
        :param device: torch device
        :param custom_objects: values replacing saved generator hyperparameters (``learning_rate``, a schedule, ...),
            as SB3's ``custom_objects``
        :param action_mask_fn: the masks function the trainer was built with, if any (not saved)
        :param kwargs: further replacements, as for ``DecPPO.load`` (``seed``, ...)
        """
        member, file_format, tensor_members = cls._file_layout_of(path)
        config, members = read_model_file(path, member, file_format, cls.__name__, tensor_members,
                                          check_config=cls._check_file_config)
        path = model_load_path(path, cls.__name__)
        env = cls._loading_env(env)  # outside loading_from: an env the user got wrong is not the file's fault
        with loading_from(path, member, cls.__name__, tensor_members):
            return cls._from_file(config, members, path, env=env, demos=demos, device=device,
                                  action_mask_fn=action_mask_fn, overrides={**(custom_objects or {}), **kwargs})

    @classmethod
    def _loading_env(cls, env: Any) -> Any:
        """The env :meth:`load` builds the generator on: a VecEnv as it is, anything else through :func:`as_vec_env`."""
        if isinstance(env, str) or (env is not None and not isinstance(env, VecEnv)):
            return as_vec_env(env, 1, None)
        return env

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
    ) -> DemoTrainer:
        """The trainer a file's settings and tensors describe (called by :meth:`load` inside ``loading_from``)."""
        raise NotImplementedError


#: the keys of a tensor member that hold a module's or an optimizer's state dict (checked as such before use)
STATE_DICT_KEYS = ("policy", "reward_net", "discriminator")


def check_members_hold(path: os.PathLike[str], members: dict[str, Any], keys: dict[str, tuple[str, ...]]) -> None:
    """Refuse a tensor member that is not a dict with the keys ``save`` writes, or whose networks' and optimizers'
    entries are not state dicts, naming the file, the member and the key."""
    for member, wanted in keys.items():
        data = members[member]
        if not isinstance(data, dict) or any(k not in data for k in wanted):
            raise ValueError(f"{str(path)!r}: member {member!r} must be a dict with the keys {list(wanted)}")
        check_state_dicts(data, str(path), member,
                          tuple(k for k in wanted if k in STATE_DICT_KEYS or k.endswith("optimizer")))


def generator_from_file(
    config: dict[str, Any],
    gen_tensors: dict[str, Any],
    env: VecEnv | None,
    path: os.PathLike[str],
    member: str,
    device: th.device | str,
    overrides: dict[str, Any],
    algo_class: type,
) -> Any:
    """A DecPPO generator from a trainer file's ``generator`` settings and its policy tensors, with the observation
    statistics the file holds (``obs_normalization``): on ``env`` (wrapped in a ``VecNormalize`` holding them unless
    it is one), or, without an env, kept for ``predict`` and ``agent_policy`` on raw observations.

    :param config: the file's settings
    :param gen_tensors: the generator's tensor member (``policy``, ``policy.optimizer``)
    :param env: the VecEnv to train on, or ``None``
    :param path: the file, for the messages
    :param member: the JSON member, for the messages
    :param device: torch device
    :param overrides: replacements of saved hyperparameters
    :param algo_class: the generator's class
    """
    stats = config.get("obs_normalization")
    if stats is not None:
        obs_dim = AgentLayout.from_dict(config["layout"]).global_obs_dim
        stats = ObsNormalization.from_json(stats, obs_dim, f"{str(path)!r}: member {member!r}")
        if env is not None and not isinstance(env, VecNormalize):
            env = stats.wrap(env)  # training goes on in the scaling the file holds
    gen_algo = dec_ppo_from_json(
        config["generator"],
        {"policy": gen_tensors["policy"], "policy.optimizer": gen_tensors["policy.optimizer"]},
        env,
        device=device,
        overrides=overrides,
        algo_class=algo_class,
    )
    gen_algo.file_obs_normalization = stats if env is None else None
    return gen_algo
