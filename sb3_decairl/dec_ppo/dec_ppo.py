"""Dec-PPO (paper section 3.2): PPO with decentralized actors, a centralized critic and per-agent clipping."""

from __future__ import annotations

import contextlib
import inspect
import io
import os
import zipfile
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

import numpy as np
import torch as th
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from torch.nn import functional as F

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.env_checks import EnvStepChecker, install_copy_checks
from sb3_decairl.evaluation.masks import evaluate_callbacks_with_masks, match_eval_normalization
from sb3_decairl.common.files import atomic_write
from sb3_decairl.common.joint_env import agent_layout_of, as_vec_env, vec_env_mask_getter
from sb3_decairl.persistence.archive import (loading_from, make_parent_folder, model_load_path, model_save_path,
                                             open_model_archive, read_model_file, write_model_file)
from sb3_decairl.persistence.tensors import check_state_dicts
from sb3_decairl.common.obs_normalization import ObsNormalization
from sb3_decairl.common.limits import MAX_BATCH_SIZE, MAX_N_STEPS, MAX_ROLLOUT_STEPS
from sb3_decairl.common.validation import check_float, check_int
from sb3_decairl.common.raw_terminal_obs import RAW_TERMINAL_KEY, keep_raw_terminal_observations
from sb3_decairl.dec_ppo.buffers import DecRolloutBuffer, DecRolloutBufferSamples
from sb3_decairl.dec_ppo.policies import DecActorCriticPolicy, LocalPolicy, has_per_agent_actor_weights

RewardFn = Callable[..., Any]
#: rollout arrays passed to ``reward_fn`` by keyword when it names them (or takes ``**kwargs``)
_REWARD_FN_EXTRAS = ("terminated", "truncated", "action_masks", "agent_log_probs")


def _accepts_keyword(fn: Callable[..., Any], name: str) -> bool:
    """Whether ``fn`` takes the keyword argument ``name`` (by name or through ``**kwargs``)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    if name in params and params[name].kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD):
        return True
    return any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


_PPO_PARAMETERS = list(inspect.signature(PPO.__init__).parameters)[3:]


def _is_schedule_or_non_negative(name: str, value: Any) -> None:
    # 0 is a value a schedule ends at (a file saved there holds it) and what rl-zoo3's enjoy loads with
    if not callable(value):
        check_float(name, value, minimum=0.0)


def check_ppo_arguments(env: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    """Refuse PPO hyperparameters that SB3 would accept and fail on later (or assert on), with a ``ValueError`` /
    ``TypeError`` naming the argument: ``n_steps``, ``batch_size``, ``n_epochs`` integers ``>= 1`` (not floats or
    bools), ``learning_rate`` and ``clip_range`` ``>= 0`` or schedules, ``gamma`` and ``gae_lambda`` in ``[0, 1]``,
    ``vf_coef`` ``>= 0``, ``max_grad_norm`` and ``target_kl`` ``> 0``, ``ent_coef`` finite, and, with advantage
    normalization, ``batch_size > 1`` and ``n_steps * n_envs > 1``; ``n_steps``, ``batch_size`` and the rollout
    ``n_steps * n_envs`` at most :data:`~sb3_decairl.common.limits.MAX_N_STEPS`,
    :data:`~sb3_decairl.common.limits.MAX_BATCH_SIZE` and :data:`~sb3_decairl.common.limits.MAX_ROLLOUT_STEPS`.

    :param env: the env argument (its ``num_envs`` when it is a VecEnv)
    :param args: PPO's positional arguments after ``policy`` and ``env``
    :param kwargs: PPO's keyword arguments
    """
    if len(args) > len(_PPO_PARAMETERS):
        raise TypeError(f"DecPPO takes at most {len(_PPO_PARAMETERS)} positional PPO arguments, got {len(args)}")
    given = dict(zip(_PPO_PARAMETERS, args))
    twice = sorted(set(given) & set(kwargs))
    if twice:
        raise TypeError(f"DecPPO got the arguments {twice} both by position and by keyword")
    given.update(kwargs)
    maxima = {"n_steps": MAX_N_STEPS, "batch_size": MAX_BATCH_SIZE, "n_epochs": None}
    for name, maximum in maxima.items():
        if name in given:
            check_int(name, given[name], minimum=1, maximum=maximum)
    n_envs = env.num_envs if isinstance(env, VecEnv) else 1
    if int(given.get("n_steps", 2048)) * n_envs > MAX_ROLLOUT_STEPS:
        raise ValueError(f"n_steps * n_envs must be <= {MAX_ROLLOUT_STEPS} (the rows of one rollout), got "
                         f"n_steps={given.get('n_steps', 2048)} and {n_envs} env(s)")
    for name in ("learning_rate", "clip_range"):
        if name in given:
            _is_schedule_or_non_negative(name, given[name])
    if given.get("clip_range_vf") is not None:
        _is_schedule_or_non_negative("clip_range_vf", given["clip_range_vf"])
    for name in ("gamma", "gae_lambda"):
        if name in given:
            check_float(name, given[name], minimum=0.0, maximum=1.0)
    if "vf_coef" in given:
        check_float("vf_coef", given["vf_coef"], minimum=0.0)
    if "ent_coef" in given:
        check_float("ent_coef", given["ent_coef"])
    if "max_grad_norm" in given:
        check_float("max_grad_norm", given["max_grad_norm"], minimum=0.0, strict_minimum=True)
    if given.get("target_kl") is not None:
        check_float("target_kl", given["target_kl"], minimum=0.0, strict_minimum=True)
    if "sde_sample_freq" in given:
        check_int("sde_sample_freq", given["sde_sample_freq"], minimum=-1)
    for name in ("normalize_advantage", "use_sde"):
        if name in given and not isinstance(given[name], (bool, np.bool_)):
            raise TypeError(f"{name} must be a bool, got {given[name]!r}")
    policy_kwargs = given.get("policy_kwargs")
    if policy_kwargs is not None and not isinstance(policy_kwargs, dict):
        raise TypeError(f"policy_kwargs must be a dict or None, got {type(policy_kwargs).__name__}")
    if given.get("normalize_advantage", True):
        if given.get("batch_size", 64) < 2:
            raise ValueError("batch_size must be >= 2 with normalize_advantage=True (a batch of 1 has no spread)")
        if int(given.get("n_steps", 2048)) * n_envs < 2:
            raise ValueError(
                f"n_steps * n_envs must be >= 2 with normalize_advantage=True, got n_steps={given.get('n_steps')} "
                f"and {n_envs} env(s)"
            )


def dec_ppo_policy_loss(
    advantages: th.Tensor, log_probs: th.Tensor, old_log_probs: th.Tensor, clip_range: float
) -> tuple[th.Tensor, th.Tensor]:
    """Dec-PPO's clipped surrogate loss: each agent's ratio is clipped on its own, with the common advantage.

    ``L_i = mean(min(ratio_i A, clip(ratio_i, 1 - eps, 1 + eps) A))`` and the loss is ``-sum_i L_i``.

    :param advantages: centralized advantages ``[B]`` (already normalized if wanted), or one advantage per agent
        ``[B, n_agents]`` (per-agent critics, as the MA-AIRL baseline's generator has): agent i's ratio then
        multiplies its own advantage
    :param log_probs: current per-agent log-probs ``[B, n_agents]``
    :param old_log_probs: per-agent log-probs at collection ``[B, n_agents]``
    :param clip_range: epsilon
    :return: the policy loss (scalar) and the ratios ``[B, n_agents]``
    """
    ratio = th.exp(log_probs - old_log_probs)
    adv = advantages.unsqueeze(1) if advantages.dim() == 1 else advantages
    surrogate = th.min(adv * ratio, adv * th.clamp(ratio, 1 - clip_range, 1 + clip_range))
    return -surrogate.mean(dim=0).sum(), ratio


def dec_ppo_entropy_loss(entropies: th.Tensor | None, log_probs: th.Tensor) -> th.Tensor:
    """``-sum_i mean(H_i)``; without analytical entropies SB3's estimate ``-mean(-log_prob)`` of the joint policy."""
    if entropies is None:
        return -th.mean(-log_probs.sum(dim=1))
    return -entropies.mean(dim=0).sum()


class DecPPO(PPO):
    """Dec-PPO: decentralized actors with per-agent PPO clipping and one centralized critic.

    Every argument of SB3's :class:`~stable_baselines3.PPO` keeps its name, default and meaning; the policy must be
    a :class:`DecActorCriticPolicy` (``"DecMlpPolicy"``, also reachable as ``"MlpPolicy"``). The agent layout comes
    from ``policy_kwargs["agent_layout"]`` or from the env (``agent_layout`` attribute of the VecEnv or its envs).

    Differences from PPO, all in the policy update and the rollout:

    - per agent i, ``ratio_i = exp(log pi_i - log pi_i_old)`` is clipped on its own with the common advantage;
      the policy loss is ``-sum_i L_i``, the entropy loss ``-sum_i mean(H_i)``;
    - ``target_kl`` early stopping uses the approximate KL of the joint policy (product of the agents'), which
      is the sum of the agents' KLs; ``train/clip_fraction`` is the mean of the agents' clip fractions;
    - invalid-action masks (sb3-contrib format, joint mask = agents' masks concatenated) are used whenever the
      env offers them: a VecEnv with an ``action_masks()`` method (preferred) or envs with one;
    - ``reward_fn(obs, actions, next_obs, dones) -> rewards`` (argument or attribute), when set, relabels the whole
      rollout in one call before advantages are computed; it may also take ``terminated``, ``truncated``,
      ``action_masks`` and ``agent_log_probs`` by keyword (see :meth:`collect_rollouts`);
    - ``aux_loss_fn() -> scalar tensor`` (attribute), when set, is added to every minibatch loss (logged as
      ``train/aux_loss``): the trainers' behaviour-cloning term.

    :param policy: ``"DecMlpPolicy"`` or a :class:`DecActorCriticPolicy` subclass
    :param env: the joint env (an SB3 ``VecEnv``, a gymnasium env or a registered id)
    :param args: PPO's further positional arguments, in PPO's order (``learning_rate``, ``n_steps``, ...)
    :param reward_fn: optional reward hook (keyword only); ``None`` learns from the env reward exactly as PPO does
    :param kwargs: PPO's keyword arguments, with PPO's names, defaults and meaning
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "DecMlpPolicy": DecActorCriticPolicy,
        "MlpPolicy": DecActorCriticPolicy,
    }
    policy: DecActorCriticPolicy
    rollout_buffer: DecRolloutBuffer
    #: the file :meth:`save` writes: its JSON member, its format and its tensor member (:mod:`sb3_decairl.persistence`)
    file_layout: ClassVar[tuple[str, str, tuple[str, ...]]] = ("dec_ppo.json", "sb3_decairl.DecPPO/1", ("generator.pth",))

    def __init__(
        self,
        policy: str | type[DecActorCriticPolicy],
        env: GymEnv | str,
        *args: Any,
        reward_fn: RewardFn | None = None,
        **kwargs: Any,
    ) -> None:
        if reward_fn is not None and not callable(reward_fn):
            raise TypeError(f"reward_fn must be callable or None, got {type(reward_fn).__name__}")
        if isinstance(env, ParallelEnv):  # a PettingZoo parallel env: its joint gymnasium view (JointEnv)
            env = as_vec_env(env)
        check_ppo_arguments(env, args, kwargs)
        self.reward_fn = reward_fn
        #: optional extra loss, called once per minibatch and added to it (the trainers' behaviour-cloning term, a
        #: :class:`sb3_decairl.trainers.bc_loss.BCLoss`); not saved, as ``reward_fn``
        self.aux_loss_fn: Callable[[], th.Tensor] | None = None
        self.last_rollout_true_rewards: np.ndarray | None = None
        super().__init__(policy, env, *args, **kwargs)

    # ------------------------------------------------------------------ setup
    @property
    def agent_layout(self) -> AgentLayout:
        """The agents' layout (from ``policy_kwargs`` or the env)."""
        return self.policy.agent_layout

    def _layout_from_env(self) -> AgentLayout:
        if self.env is None:
            raise ValueError("DecPPO needs an agent layout: give an env with `agent_layout` or policy_kwargs['agent_layout']")
        try:
            return agent_layout_of(self.env)
        except ValueError as error:
            raise ValueError(f"{error}; or give policy_kwargs['agent_layout']") from error

    def _setup_model(self) -> None:
        agent_layout = self.policy_kwargs.get("agent_layout")
        if agent_layout is None:
            agent_layout = self._layout_from_env()
        elif isinstance(agent_layout, dict):
            agent_layout = AgentLayout.from_dict(agent_layout)
        if not isinstance(agent_layout, AgentLayout):
            raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
        if self.env is not None:
            try:
                env_layout = agent_layout_of(self.env)
            except ValueError:
                env_layout = None
            diff = None if env_layout is None else env_layout.difference(agent_layout)
            if diff is not None:
                raise ValueError(
                    f"policy_kwargs['agent_layout'] does not match the env's agent layout: it has {diff}; leave it out "
                    "to take the env's"
                )
        self.policy_kwargs = {**self.policy_kwargs, "agent_layout": agent_layout}
        if self.rollout_buffer_class is None:
            self.rollout_buffer_class = DecRolloutBuffer
        elif not issubclass(self.rollout_buffer_class, DecRolloutBuffer):
            raise TypeError(f"rollout_buffer_class must subclass DecRolloutBuffer, got {self.rollout_buffer_class.__name__}")
        self.rollout_buffer_kwargs = {**self.rollout_buffer_kwargs, "agent_layout": agent_layout}
        super()._setup_model()
        if not isinstance(self.policy, DecActorCriticPolicy):
            raise TypeError(f"DecPPO needs a DecActorCriticPolicy, got {type(self.policy).__name__}")

    def set_parameters(  # type: ignore[override]
        self, load_path_or_dict: str | dict[str, Any], exact_match: bool = True, device: th.device | str = "auto"
    ) -> None:
        """SB3's ``set_parameters``; parameters with per-agent actor weights (saved with ``group_actors=False``, or
        before grouped actors existed) rebuild the policy with ``group_actors=False`` first, so that the saved
        optimizer state fits."""
        params = load_path_or_dict
        if not isinstance(params, dict):
            _, params, _ = load_from_zip_file(params, device=device, load_data=False)
        self.match_saved_actors(params)
        super().set_parameters(params, exact_match=exact_match, device=device)

    def match_saved_actors(self, params: dict[str, Any]) -> None:
        """Rebuild the policy with ``group_actors=False`` when ``params`` (``policy`` and ``policy.optimizer``
        state dicts) hold per-agent actor weights."""
        if self.policy.group_actors and has_per_agent_actor_weights(params.get("policy", {})):
            self.policy_kwargs = {**self.policy_kwargs, "group_actors": False}
            self._setup_model()

    def save(self, path: str | os.PathLike[str], exclude: Iterable[str] | None = None,
             include: Iterable[str] | None = None) -> None:
        """Write the model in the package's format, the one of every trainer (:mod:`sb3_decairl.persistence`): a zip
        of its settings as JSON and its weights and optimizer state as tensors, nothing pickled, written atomically
        (:func:`~sb3_decairl.common.files.atomic_write`). As SB3, a path without suffix gets ``.zip``. Hooks
        (``reward_fn``, ``aux_loss_fn``) are not saved; SB3's pickled zip is :meth:`save_sb3_zip`'s.

        :param path: the file
        :param exclude: unused (SB3's argument: the file holds the settings, the weights and the counters only)
        :param include: unused (SB3's argument)
        """
        from sb3_decairl.dec_ppo.json_state import dec_ppo_to_json

        member, file_format, (tensor_member,) = self.file_layout
        data, tensors = dec_ppo_to_json(self)
        write_model_file(path, member, {"format": file_format, "generator": data}, {tensor_member: tensors})

    @classmethod
    def load(  # type: ignore[override]
        cls, path: str | os.PathLike[str], env: GymEnv | None = None, device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None, print_system_info: bool = False, force_reset: bool = True,
        **kwargs: Any,
    ) -> DecPPO:
        """Read a file written by :meth:`save`, without unpickling anything (JSON, and tensors read with
        ``torch.load(weights_only=True)``, checked against the format's schema first). SB3's pickled zips (from
        :meth:`save_sb3_zip`, or ``DecPPO.save`` up to 0.1.0) are refused, naming :meth:`load_sb3_zip`.

        :param path: the zip written by :meth:`save`
        :param env: env to continue training on (``None``: prediction only)
        :param device: torch device
        :param custom_objects: values replacing saved ones (SB3's argument)
        :param print_system_info: unused (SB3's argument)
        :param force_reset: unused: a loaded model always resets its env before the next ``learn``
        :param kwargs: further values replacing saved ones, as ``custom_objects``
        """
        from sb3_decairl.dec_ppo.json_state import dec_ppo_from_json

        member, file_format, tensor_members = cls.file_layout
        target = model_load_path(path, cls.__name__)
        with contextlib.suppress(zipfile.BadZipFile), open_model_archive(target, f"{cls.__name__} file") as archive:
            if member not in archive.namelist() and "data" in archive.namelist():
                raise ValueError(f"{str(target)!r} is SB3's pickled format (DecPPO.save_sb3_zip, or DecPPO.save up to "
                                 f"0.1.0), which {cls.__name__}.load never unpickles; if you trust the file, read it with "
                                 f"{cls.__name__}.load_sb3_zip")
        config, tensors = read_model_file(target, member, file_format, cls.__name__, tensor_members)
        check_state_dicts(tensors[tensor_members[0]], str(target), tensor_members[0], ("policy", "policy.optimizer"),
                          exact=True)
        with loading_from(target, member, cls.__name__, tensor_members):
            return dec_ppo_from_json(config["generator"], tensors[tensor_members[0]], env, device,
                                     {**(custom_objects or {}), **kwargs}, cls)

    def save_sb3_zip(self, path: str | os.PathLike[str] | io.BufferedIOBase, exclude: Iterable[str] | None = None,
                     include: Iterable[str] | None = None) -> None:
        """SB3's own ``save`` (a zip whose ``data`` entry is cloudpickled), written atomically to a path: for tools
        that read SB3's format. Such a file is read back only by :meth:`load_sb3_zip`, which unpickles.

        :param path: the file (or a file object)
        :param exclude: attributes not to save (SB3's argument)
        :param include: attributes to save that are excluded by default (SB3's argument)
        """
        if not isinstance(path, (str, os.PathLike)):
            super().save(path, exclude=exclude, include=include)
            return
        buffer = io.BytesIO()
        super().save(buffer, exclude=exclude, include=include)
        make_parent_folder(model_save_path(path))
        atomic_write(model_save_path(path), buffer.getvalue())

    @classmethod
    def load_sb3_zip(cls, path: str | os.PathLike[str] | io.BufferedIOBase, env: GymEnv | None = None,
                     device: th.device | str = "auto", custom_objects: dict[str, Any] | None = None,
                     print_system_info: bool = False, force_reset: bool = True, **kwargs: Any) -> DecPPO:
        """SB3's ``load``, unchanged: **it unpickles**. SB3 reads the ``data`` entry of its zip with cloudpickle
        (classes, schedules, spaces), so a crafted file runs code when loaded: use it only for files you made
        yourself or got from someone you trust (:meth:`save_sb3_zip`'s, ``DecPPO.save``'s up to 0.1.0).
        :meth:`load` reads the package's own format, without unpickling.

        :param path: the zip written by :meth:`save_sb3_zip` (or a file object)
        :param env: env to continue training on
        :param device: torch device
        :param custom_objects: values replacing saved ones (SB3's argument)
        :param print_system_info: print the system info of the saving and the loading machine
        :param force_reset: reset the env before the next ``learn``
        :param kwargs: further attributes to set (SB3's argument)
        """
        if isinstance(path, (str, os.PathLike)):
            path = cls._sb3_zip_path(path)
        return super().load(path, env=env, device=device, custom_objects=custom_objects,
                            print_system_info=print_system_info, force_reset=force_reset, **kwargs)

    @classmethod
    def _sb3_zip_path(cls, path: str | os.PathLike[str]) -> str:
        """The file :meth:`load_sb3_zip` reads at ``path`` (``.zip`` appended as SB3 does), once it is known to be a
        regular file (a FIFO would block SB3's open, a directory fail with ``IsADirectoryError``) and not a file of
        the package's format (SB3 would fail with a bare ``AssertionError``)."""
        member = cls.file_layout[0]
        target = model_load_path(path, f"{cls.__name__} (SB3 zip)")
        name = str(target)
        try:
            with open_model_archive(target, f"{cls.__name__} (SB3 zip) file") as archive:
                names = archive.namelist()
        except zipfile.BadZipFile as error:
            raise ValueError(f"{name!r} is not an SB3 zip (written by {cls.__name__}.save_sb3_zip): {error}") from error
        if "data" not in names:
            hint = (f"it is the package's own format: read it with {cls.__name__}.load" if member in names else
                    f"its members are {sorted(names)[:10]}")
            raise ValueError(f"{name!r} is not an SB3 zip (written by {cls.__name__}.save_sb3_zip): it has no 'data' "
                             f"member; {hint}")
        return name

    def _init_callback(self, callback: MaybeCallback, progress_bar: bool = False) -> BaseCallback:
        """SB3's, then SB3's ``EvalCallback`` on an env with action masks evaluates with them (as the team acts in
        training; without them an invalid action ends an onion episode at once)."""
        callback = super()._init_callback(callback, progress_bar)
        evaluate_callbacks_with_masks(callback)
        match_eval_normalization(callback)
        return callback

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "reward_fn", "aux_loss_fn", "last_rollout_true_rewards",
                "_env_step_checks"]

    def _setup_learn(self, *args: Any, **kwargs: Any) -> tuple[int, BaseCallback]:
        """SB3's, with the env's checks set up first (:meth:`_env_checks`), so that the observation the env's reset
        returns is checked too."""
        if self.env is not None:
            self._env_checks(self.env)
        return super()._setup_learn(*args, **kwargs)

    def _env_checks(self, env: VecEnv) -> EnvStepChecker:
        """The checks of ``env``'s steps (:mod:`sb3_decairl.common.env_checks`), made once per env: its copies
        wrapped where it is a ``DummyVecEnv``, and one step count that goes on across rollouts and ``learn`` calls
        (each copy's own step, the one every message names)."""
        checks = getattr(self, "_env_step_checks", None)
        if checks is None or checks[0] is not env:
            checker = EnvStepChecker(self.agent_layout, self.observation_space)
            checker.steps = install_copy_checks(env, self.agent_layout)
            checks = self._env_step_checks = (env, checker)
        return checks[1]

    # ------------------------------------------------------------------ rollout
    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Actions as sent to the env: unsquashed (gSDE ``squash_output``) or clipped to the bounds for Box."""
        if self.agent_layout.is_discrete:
            return actions
        if self.policy.squash_output:
            return self.policy.unscale_action(actions)
        return np.clip(actions, self.action_space.low, self.action_space.high)  # type: ignore[union-attr]

    def _step_extras(
        self, new_obs: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]], vec_normalize: VecNormalize | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Next observations (true terminal ones at episode ends), their raw version, the timeout bootstraps and
        which envs were truncated (ended by a time limit rather than in a terminal state)."""
        next_obs = np.array(new_obs, dtype=np.float32)
        # without VecNormalize the raw next observations are the same array (the buffer copies what it stores)
        raw_next = next_obs if vec_normalize is None else vec_normalize.get_original_obs().astype(np.float32)
        value_dim = self.policy.value_dim
        bootstraps = np.zeros((len(dones), value_dim) if value_dim > 1 else len(dones), dtype=np.float32)
        truncations = np.zeros(len(dones), dtype=bool)
        for idx in np.flatnonzero(dones):
            truncations[idx] = bool(infos[idx].get("TimeLimit.truncated", False))
            terminal = infos[idx].get("terminal_observation")
            if terminal is None:
                continue
            next_obs[idx] = terminal
            if vec_normalize is not None:
                raw_next[idx] = infos[idx][RAW_TERMINAL_KEY]
        bootstrapped = [i for i in np.flatnonzero(truncations) if infos[i].get("terminal_observation") is not None]
        if bootstrapped:
            with th.no_grad():
                values = self.policy.predict_values(obs_as_tensor(next_obs[bootstrapped], self.device))
            bootstraps[bootstrapped] = self.gamma * values.cpu().numpy().reshape(bootstraps[bootstrapped].shape)
        return next_obs, raw_next, bootstraps, truncations

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Collect a rollout as SB3 does, keeping the Dec-PPO extras, then set the rewards and advantages.

        After collection, and before returns/advantages: if ``reward_fn`` is set it is called once,
        ``rewards = reward_fn(obs, actions, next_obs, dones)`` on arrays flattened step-major over
        ``n_steps * n_envs`` (raw global obs and next obs, the actions sent to the env, episode-end flags; see
        :meth:`DecRolloutBuffer.transitions`); its ``[N]`` rewards replace the env's. A hook that names them (or
        takes ``**kwargs``) also gets, by keyword, ``terminated`` and ``truncated`` (``[N]`` bool), ``action_masks``
        (``[N, sum_i n_i]`` bool, or ``None`` without masks) and ``agent_log_probs`` (``[N, n_agents]``: the
        behaviour policy's log-probs of the actions taken, under those masks). Then the timeout bootstrap
        ``gamma * V(terminal_obs)`` of truncated episodes is added. Without a hook this is SB3's PPO rollout.

        :param env: the training env
        :param callback: called at every step and at rollout start and end
        :param rollout_buffer: a :class:`DecRolloutBuffer`
        :param n_rollout_steps: steps per env
        :return: False if the callback stopped the rollout early
        """
        assert self._last_obs is not None, "No previous observation was provided"
        if not isinstance(rollout_buffer, DecRolloutBuffer):
            raise TypeError(f"DecPPO needs a DecRolloutBuffer, got {type(rollout_buffer).__name__}")
        self.policy.set_training_mode(False)
        n_steps = 0
        rollout_buffer.reset()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        get_masks = vec_env_mask_getter(env, self.agent_layout, as_bool=False)  # checked before they become bool
        vec_normalize = self.get_vec_normalize_env()
        if vec_normalize is not None:
            keep_raw_terminal_observations(vec_normalize)
        check = self._env_checks(env)

        callback.on_rollout_start()

        while n_steps < n_rollout_steps:
            if self.use_sde and self.sde_sample_freq > 0 and n_steps % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)

            action_masks = get_masks() if get_masks is not None else None
            raw_obs = None if vec_normalize is None else vec_normalize.get_original_obs()
            # the observations and masks after each copy's step `check.steps` (0: after the reset); the observations
            # of later steps are checked as soon as env.step returns them
            if n_steps == 0:
                check.observations(self._last_obs if raw_obs is None else raw_obs, check.steps)
            check.action_masks(action_masks, check.steps)
            if action_masks is not None and action_masks.dtype != bool:
                action_masks = action_masks.astype(bool)
            with th.no_grad():
                obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                actions, values, agent_log_probs = self.policy.forward_per_agent(obs_tensor, action_masks=action_masks)
            actions = actions.cpu().numpy()
            env_actions = self._env_actions(actions)

            new_obs, rewards, dones, infos = env.step(env_actions)
            check.steps += 1
            check.observations(new_obs if vec_normalize is None else vec_normalize.get_original_obs(), check.steps)
            check.rewards(rewards if vec_normalize is None else vec_normalize.get_original_reward(), check.steps)
            check.dones(dones, check.steps)
            self.num_timesteps += env.num_envs

            callback.update_locals(locals())
            if not callback.on_step():
                return False

            self._update_info_buffer(infos, dones)
            n_steps += 1

            next_obs, raw_next_obs, bootstraps, truncations = self._step_extras(new_obs, dones, infos, vec_normalize)
            if dones.any():
                ended = np.flatnonzero(dones)
                check.observations(raw_next_obs[ended], check.steps, "terminal observation", copies=ended)
            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                values,
                agent_log_probs.sum(dim=1),
                agent_log_probs=agent_log_probs,
                next_obs=next_obs,
                dones=dones,
                truncations=truncations,
                env_actions=env_actions,
                raw_obs=raw_obs,
                raw_next_obs=raw_next_obs,
                true_rewards=None if vec_normalize is None else vec_normalize.get_original_reward(),
                bootstraps=bootstraps,
                action_masks=action_masks,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))  # type: ignore[arg-type]

        self._set_rollout_rewards(rollout_buffer)
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _set_rollout_rewards(self, rollout_buffer: DecRolloutBuffer) -> None:
        """Relabel with ``reward_fn`` (when set), add the timeout bootstraps, log true and relabelled rewards."""
        data = rollout_buffer.transitions()
        self.last_rollout_true_rewards = data["true_rewards"].copy()
        self.logger.record("rollout/true_reward_mean", float(np.mean(data["true_rewards"])))
        if self.reward_fn is None:
            rollout_buffer.finalize_rewards(None)
            return
        extras = {key: data.get(key) for key in _REWARD_FN_EXTRAS if _accepts_keyword(self.reward_fn, key)}
        rewards = self.reward_fn(data["obs"], data["actions"], data["next_obs"], data["dones"], **extras)
        if isinstance(rewards, th.Tensor):
            rewards = rewards.detach().cpu().numpy()
        rewards = np.asarray(rewards, dtype=np.float32)
        n, value_dim = len(data["dones"]), self.policy.value_dim
        if value_dim > 1:
            if rewards.shape != (n, value_dim):
                raise ValueError(f"reward_fn must return one reward per agent critic (shape {(n, value_dim)}), got shape {rewards.shape}")
        elif rewards.shape not in ((n,), (n, 1)):
            raise ValueError(f"reward_fn must return {n} rewards (shape [N]), got shape {rewards.shape}")
        else:
            rewards = rewards.reshape(-1)
        rollout_buffer.finalize_rewards(rewards)
        self.logger.record("rollout/relabelled_reward_mean", float(np.mean(rewards)))

    # ------------------------------------------------------------------ update
    def _minibatch_loss(
        self, batch: DecRolloutBufferSamples, clip_range: float, clip_range_vf: float | None
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        """The paper's loss on one minibatch: ``-sum_i L_i + ent_coef * (-sum_i H_i) + vf_coef * (V - V_targ)^2``.

        :return: the loss and its statistics (tensors; per-agent ones ``[n_agents]``)
        """
        values, log_probs, entropies = self.policy.evaluate_actions_per_agent(
            batch.observations, batch.actions, batch.action_masks
        )
        values = values.reshape(batch.returns.shape)
        advantages = batch.advantages
        if self.normalize_advantage and len(advantages) > 1:
            # per column: the one centralized advantage, or each agent's own (per-agent critics)
            advantages = (advantages - advantages.mean(dim=0)) / (advantages.std(dim=0) + 1e-8)
        policy_loss, ratio = dec_ppo_policy_loss(advantages, log_probs, batch.old_agent_log_prob, clip_range)
        if clip_range_vf is not None:
            values = batch.old_values + th.clamp(values - batch.old_values, -clip_range_vf, clip_range_vf)
        value_loss = F.mse_loss(batch.returns, values)
        entropy_loss = dec_ppo_entropy_loss(entropies, log_probs)
        loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
        aux_loss = None if self.aux_loss_fn is None else self.aux_loss_fn()
        if aux_loss is not None:
            loss = loss + aux_loss
        with th.no_grad():
            joint_log_ratio = log_probs.sum(dim=1) - batch.old_log_prob
            agent_log_ratio = log_probs - batch.old_agent_log_prob
            stats = {
                "policy_gradient_loss": policy_loss.detach(),
                "value_loss": value_loss.detach(),
                "entropy_loss": entropy_loss.detach(),
                "approx_kl": th.mean((th.exp(joint_log_ratio) - 1) - joint_log_ratio),
                "agent_clip_fraction": th.mean((th.abs(ratio - 1) > clip_range).float(), dim=0),
                "agent_approx_kl": th.mean((th.exp(agent_log_ratio) - 1) - agent_log_ratio, dim=0),
            }
            if entropies is not None:
                stats["agent_entropy"] = entropies.mean(dim=0)
            if aux_loss is not None:
                stats["aux_loss"] = aux_loss.detach()
        return loss, stats

    def train(self) -> None:
        """Update the actors and the critic on the collected rollout (:meth:`_minibatch_loss` per minibatch).

        As SB3's PPO: ``n_epochs`` passes over minibatches of ``batch_size``, gradient clipping, and ``target_kl``
        early stopping on the approximate KL of the joint policy (the sum of the agents' KLs).
        """
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_range_vf = None if self.clip_range_vf is None else self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        history: list[dict[str, th.Tensor]] = []
        epoch_kls: list[th.Tensor] = []
        loss = th.zeros(())
        for epoch in range(self.n_epochs):
            epoch_kls = []
            stop = False
            for batch in self.rollout_buffer.get(self.batch_size):
                loss, stats = self._minibatch_loss(batch, clip_range, clip_range_vf)
                history.append(stats)
                epoch_kls.append(stats["approx_kl"])
                if self.target_kl is not None and stats["approx_kl"].item() > 1.5 * self.target_kl:
                    stop = True
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {stats['approx_kl'].item():.2f}")
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1
            if stop:
                break
        self._log_training(history, epoch_kls, loss, clip_range, clip_range_vf)

    def _log_training(
        self,
        history: list[dict[str, th.Tensor]],
        last_epoch_kls: list[th.Tensor],
        loss: th.Tensor,
        clip_range: float,
        clip_range_vf: float | None,
    ) -> None:
        """SB3 PPO's ``train/*`` records, plus each agent's entropy, clip fraction, approximate KL (and std)."""
        means = {key: th.stack([h[key] for h in history]).mean(dim=0).cpu().numpy() for key in history[0]}
        explained_var = explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten())
        for key in ("entropy_loss", "policy_gradient_loss", "value_loss", "aux_loss"):
            if key in means:
                self.logger.record(f"train/{key}", float(means[key]))
        self.logger.record("train/approx_kl", float(th.stack(last_epoch_kls).mean()) if last_epoch_kls else float("nan"))
        self.logger.record("train/clip_fraction", float(np.mean(means["agent_clip_fraction"])))
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance", explained_var)
        for i, agent in enumerate(self.agent_layout.agents):
            if "agent_entropy" in means:
                self.logger.record(f"train/{agent}/entropy", float(means["agent_entropy"][i]))
            self.logger.record(f"train/{agent}/clip_fraction", float(means["agent_clip_fraction"][i]))
            self.logger.record(f"train/{agent}/approx_kl", float(means["agent_approx_kl"][i]))
        if not self.agent_layout.is_discrete:
            stds = [self.policy.agent_std(a).mean().item() for a in self.agent_layout.agents]
            self.logger.record("train/std", float(np.mean(stds)))
            for agent, std in zip(self.agent_layout.agents, stds):
                self.logger.record(f"train/{agent}/std", std)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)

    # ------------------------------------------------------------------ inference
    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint actions for global observations (SB3 semantics) with optional joint ``action_masks``.

        ``EvalCallback``/``evaluate_policy`` pass no masks; on the onion-sorting env an invalid action ends the
        episode, so evaluate with masks (or the expert's envs) when that matters.
        """
        if self.file_obs_normalization is not None and self.get_vec_normalize_env() is None:
            observation = self.file_obs_normalization.normalize(observation)
        return self.policy.predict(observation, state, episode_start, deterministic, action_masks=action_masks)

    #: observation statistics read from a model's file, applied to raw observations in ``predict`` and carried by
    #: ``agent_policy`` while no ``VecNormalize`` env is attached (DecAIRL loaded for prediction)
    file_obs_normalization: ObsNormalization | None = None

    def obs_normalization(self) -> ObsNormalization | None:
        """The observation scaling the policy acts under: its ``VecNormalize`` env's, else the one read from a file."""
        vec_normalize = self.get_vec_normalize_env()
        if vec_normalize is not None:
            return ObsNormalization.of(vec_normalize)
        return self.file_obs_normalization

    def agent_policy(self, agent: str | int) -> LocalPolicy:
        """A standalone copy of one agent's actor, for decentralized execution.

        When the model trains under ``VecNormalize`` (with ``norm_obs``), or was loaded with such statistics from its
        file, the copy carries the agent's slice of them and ``clip_obs`` (the whole state for ``actor_obs="global"``),
        so it reads raw observations and acts as the joint policy did on the normalized ones.
        """
        local = self.policy.local_policy(agent)
        stats = self.obs_normalization()
        if stats is not None:
            mean, var = stats.mean, stats.var
            if not local.input_is_global:
                part = self.agent_layout.obs_slices[self.agent_layout.index(agent)]
                mean, var = mean[part], var[part]
            local.set_obs_normalization(mean, var, stats.clip_obs, stats.epsilon)
        return local

    @property
    def policies(self) -> dict[str, LocalPolicy]:
        """The vector of decentralized policies, one :class:`LocalPolicy` per agent (in layout order), as the trainers'."""
        return {agent: self.agent_policy(agent) for agent in self.agent_layout.agents}
