"""Behaviour cloning per agent on local observations: the floor every IRL method must beat.

Each agent's actor is fitted by maximum likelihood to its demonstrated actions, on its own local observation only
(as Dec-AIRL's actors, so the result deploys the same way), under the demonstrations' action masks. No env steps,
no reward: it is Dec-AIRL's behaviour-cloning warm start (:meth:`DecAIRL.pretrain_bc`) run alone.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import MaybeCallback
from tqdm.auto import tqdm

from sb3_decairl.common.trainer_callbacks import for_trainer
from sb3_decairl.dec_airl.dec_airl import DecAIRL


class BC(DecAIRL):
    """Per-agent behaviour cloning with DecAIRL's face (``BC(env, demos).learn(T)``, ``predict``, ``save``/``load``,
    ``agent_policy``, callbacks, progress bar, tensorboard).

    The budget of :meth:`learn` is counted in demonstration rows fitted (``epochs = ceil(T / usable rows)``), since
    behaviour cloning takes no env steps; ``num_timesteps`` counts the rows fitted so far. The env gives the spaces,
    the agent layout and the action masks' rule. Arguments are :class:`DecAIRL`'s; the behaviour-cloning ones
    (``bc_batch_size``, ``bc_lr``) set the fit. The discriminator's arguments have no effect and there is no
    learned reward (:meth:`reward` raises).
    """

    def __init__(self, env: Any, demos: Any, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("n_disc_updates_per_round", 0)
        kwargs.setdefault("reward_hid_sizes", ())
        actor_obs = (kwargs.get("policy_kwargs") or {}).get("actor_obs", "local")
        if actor_obs != "local":
            raise ValueError(f"BC fits each agent on its own local observation; got policy_kwargs['actor_obs']={actor_obs!r}")
        super().__init__(env, demos, *args, **kwargs)
        if self.gen_algo.policy.actor_obs != "local":
            raise ValueError("BC fits each agent on its own local observation; the given gen_algo's actors read the global state")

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

    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """Behaviour cloning learns no reward."""
        raise NotImplementedError("BC learns no reward; use DecAIRL (or MAAIRL) for a learned reward")
