"""Behaviour cloning per agent on local observations: the floor every IRL method must beat.

Each agent's actor is fitted by maximum likelihood to its demonstrated actions, on its own local observation only
(as Dec-AIRL's actors, so the result deploys the same way), under the demonstrations' action masks. No env steps,
no reward: the trainers' behaviour-cloning warm start (:meth:`~sb3_decairl.trainers.base.DemoTrainer.pretrain_bc`)
run alone, on a DecPPO policy built as Dec-AIRL's generator is.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.vec_env import VecEnv
from tqdm.auto import tqdm

from sb3_decairl.configs.baselines import BCConfig
from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.json_state import dec_ppo_to_json
from sb3_decairl.trainers.base import DemoTrainer, check_members_hold, dec_ppo_generator, generator_from_file
from sb3_decairl.trainers.callbacks import for_trainer

_FORMAT = "sb3_decairl.BC/1"
#: BC files written before BC had a format of its own were DecAIRL files naming the class BC
_DEC_AIRL_LAYOUT = ("dec_airl.json", "sb3_decairl.DecAIRL/2", ("generator.pth", "reward_net.pth"))


class BC(DemoTrainer):
    """Per-agent behaviour cloning with the trainers' face (``BC(env, demos).learn(T)``, ``predict``,
    ``save``/``load``, ``agent_policy``, callbacks, progress bar, tensorboard).

    The budget of :meth:`learn` is counted in demonstration rows fitted (``epochs = ceil(T / usable rows)``), since
    behaviour cloning takes no env steps; ``num_timesteps`` counts the rows fitted so far. The env gives the spaces,
    the agent layout and the action masks' rule. There is no learned reward.

    :param env: the joint env (as :class:`~sb3_decairl.DecAIRL` takes it)
    :param demos: expert demonstrations (as :class:`~sb3_decairl.DecAIRL` takes them)
    :param policy: DecPPO policy (``"DecMlpPolicy"``)
    :param gen_algo: a ready :class:`DecPPO` whose actors are fitted (its policy's ``actor_obs`` must be ``"local"``)
    :param action_mask_fn: override of the demonstrations' masks (global obs -> joint masks)
    :param n_envs: copies when ``env`` is an id
    :param env_kwargs: the env's constructor arguments when ``env`` is an id
    :param policy_kwargs: DecPPO policy kwargs, over Dec-AIRL's ``DEFAULT_POLICY_KWARGS`` (so the actors are the same)
    :param seed: seed of the policy's initialization and of the batches
    :param verbose: SB3 verbosity
    :param tensorboard_log: tensorboard folder
    :param device: torch device
    :param bc_batch_size: demonstration rows per gradient step
    :param bc_lr: Adam learning rate
    :param normalize_obs: fit and act under ``VecNormalize``'s observation statistics (updated with the demonstration
        states first; saved in the file)
    :param gen_kwargs: further DecPPO arguments (saved with the policy; BC itself takes no PPO step)
    """

    file_layout = ("bc.json", _FORMAT, ("generator.pth",))
    #: the settings the file stores (:class:`~sb3_decairl.configs.BCConfig`: their checks, schema entries and values
    #: in earlier files)
    config_class = BCConfig
    earlier_file_layouts = (_DEC_AIRL_LAYOUT,)

    def __init__(
        self,
        env: Any,
        demos: Any,
        policy: str | type = "DecMlpPolicy",
        gen_algo: DecPPO | None = None,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        n_envs: int = 32,
        env_kwargs: dict[str, Any] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: th.device | str = "auto",
        bc_batch_size: int = 256,
        bc_lr: float = 1e-3,
        normalize_obs: bool = False,
        **gen_kwargs: Any,
    ) -> None:
        actor_obs = (policy_kwargs or {}).get("actor_obs", "local")
        if actor_obs != "local":
            raise ValueError(f"BC fits each agent on its own local observation; got policy_kwargs['actor_obs']={actor_obs!r}")
        BCConfig.from_kwargs(locals()).apply_to(self)
        self._start_bc()
        self.seed = seed
        self.verbose = verbose
        gen_algo = dec_ppo_generator(
            DecPPO, gen_algo, policy, env, n_envs=n_envs, env_kwargs=env_kwargs, seed=seed, normalize_obs=normalize_obs,
            policy_kwargs={**DEFAULT_POLICY_KWARGS, **(policy_kwargs or {})}, gen_kwargs=gen_kwargs,
            default_gen_kwargs=DEFAULT_GEN_KWARGS, verbose=verbose, tensorboard_log=tensorboard_log, device=device,
        )
        if gen_algo.policy.actor_obs != "local":
            raise ValueError("BC fits each agent on its own local observation; the given gen_algo's actors read the global state")
        self._attach(gen_algo, gen_algo.policy.agent_layout, demos, device, action_mask_fn)

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int | None = 1,
        tb_log_name: str = "BC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> BC:
        """Fit the actors on ``total_timesteps`` demonstration rows (whole epochs, at least one).

        :param total_timesteps: demonstration rows to fit on (rounded up to whole epochs)
        :param callback: SB3 callback(s), with this model as their ``model``; ``on_step`` runs after every epoch
            (returning ``False`` stops)
        :param log_interval: dump the logger every this many epochs (``bc/loss``, ``bc/epoch``)
        :param tb_log_name: tensorboard run name
        :param reset_num_timesteps: start the row count from zero
        :param progress_bar: show a progress bar over the epochs
        """
        if self.demos is None:
            raise ValueError("this BC has no demonstrations; pass demos= to BC.load or set model.demos")
        if int(total_timesteps) < 1:
            raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
        rows = len(self._expert_rows)
        n_epochs = math.ceil(int(total_timesteps) / rows)
        gen = self.gen_algo
        _, callback = gen._setup_learn(
            n_epochs * rows, for_trainer(self, callback), reset_num_timesteps=reset_num_timesteps, tb_log_name=tb_log_name, progress_bar=False
        )
        callback.on_training_start(locals(), globals())
        bar = tqdm(total=n_epochs, desc="BC epochs", disable=not progress_bar)

        def on_epoch(epoch: int, loss: float) -> bool:
            gen.num_timesteps += rows
            gen.logger.record("bc/loss", loss)
            gen.logger.record("bc/epoch", epoch + 1)
            if log_interval is not None and (epoch + 1) % log_interval == 0:
                gen.logger.dump(step=gen.num_timesteps)
            bar.update(1)
            callback.update_locals({"epoch": epoch, "loss": loss})
            return bool(callback.on_step())

        try:
            self.pretrain_bc(n_epochs, on_epoch=on_epoch)
        finally:
            bar.close()
        callback.on_training_end()
        return self

    # ------------------------------------------------------------------ persistence
    def _file_contents(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """``bc.json`` (the settings, the agent layout, the policy's hyperparameters and counters, the observation
        statistics) and ``generator.pth`` (the policy's state dict and its optimizer's)."""
        generator, gen_tensors = dec_ppo_to_json(self.gen_algo)
        stats = self.gen_algo.obs_normalization()
        config = {
            "format": _FORMAT,
            "algorithm": "BC",
            "seed": self.seed,
            **BCConfig.json_of(self),
            "bc_done": self.bc_done,
            "layout": self.agent_layout.to_dict(),
            "generator": generator,
            "obs_normalization": None if stats is None else stats.to_json(),
        }
        return config, {"generator.pth": gen_tensors}

    @classmethod
    def _check_file_config(cls, config: dict[str, Any], name: str) -> None:
        """A DecAIRL-format file is read only when it names BC (BC files were written that way before)."""
        if config.get("format") == _DEC_AIRL_LAYOUT[1] and config.get("algorithm") != "BC":
            raise ValueError(f"{name!r} holds a {config.get('algorithm', 'DecAIRL')} trainer, not a BC: load it with "
                             "sb3_decairl.algorithms.load_trainer, which reads the kind from the file")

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
    ) -> BC:
        check_members_hold(path, members, {"generator.pth": ("policy", "policy.optimizer")})
        member = _DEC_AIRL_LAYOUT[0] if config.get("format") == _DEC_AIRL_LAYOUT[1] else cls.file_layout[0]  # for messages
        gen_algo = generator_from_file(config, members["generator.pth"], env, path, member, device, overrides, DecPPO)
        trainer = cls(None, demos, gen_algo=gen_algo, action_mask_fn=action_mask_fn, seed=config["seed"], device=device,
                      **BCConfig.kwargs_of_file(config))
        trainer.bc_done = bool(config.get("bc_done", False))
        return trainer
