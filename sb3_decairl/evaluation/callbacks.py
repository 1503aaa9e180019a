"""SB3 callbacks that track the paper's learned behaviour accuracy (LBA) while training.

:class:`LBACallback` measures LBA on any states with known expert actions (a reported measure, e.g. against
the optimal policy); :class:`HeldOutDemoCallback` is model selection a user can do: it scores the policies on
demonstrations held out from training and keeps the best ones.
"""

from __future__ import annotations

import time
import copy
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.demos import JointDemos
from sb3_decairl.evaluation.behaviour_accuracy import lba


class LBACallback(BaseCallback):
    """Measure each agent's LBA on held-out states every ``eval_freq`` policy updates; optionally stop at a target.

    Measurements happen at the start of a rollout, i.e. on the policy that the last update produced
    (the first one on the untrained policy), and once more when training ends. Training stops at the
    first env step after a measurement that reached ``target``, before any further update, so the
    returned policy is the one that was measured.

    :param obs: global observations to evaluate on (e.g. held-out demonstration states)
    :param expert_actions: the expert's joint actions in those states
    :param agent_layout: the agent layout
    :param action_masks: joint action masks of those states (for envs with invalid-action masking)
    :param eval_freq: evaluate before every this many rollouts
    :param target: stop training once every agent's LBA reaches this value (``None``: never stop)
    :param verbose: print each measurement when > 0
    """

    layout = renamed_attribute("layout", "agent_layout")

    def __init__(
        self,
        obs: np.ndarray,
        expert_actions: np.ndarray,
        agent_layout: AgentLayout,
        action_masks: np.ndarray | None = None,
        eval_freq: int = 1,
        target: float | None = None,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if eval_freq < 1:
            raise ValueError(f"eval_freq must be >= 1, got {eval_freq}")
        if len(obs) != len(expert_actions):
            raise ValueError(f"obs ({len(obs)} rows) and expert_actions ({len(expert_actions)} rows) differ in length")
        self.obs = np.asarray(obs, dtype=np.float32)
        self.expert_actions = np.asarray(expert_actions)
        self.agent_layout = agent_layout
        self.action_masks = None if action_masks is None else np.asarray(action_masks, dtype=bool)
        self.eval_freq = eval_freq
        self.target = target
        self.history: list[dict[str, Any]] = []
        self._n_rollouts = 0
        self._updated_since_eval = False
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        # Returning False ends SB3's learn loop at the next env step once the target was reached.
        return not (self.target is not None and self.reached(self.target) is not None)

    def _on_rollout_start(self) -> None:
        if self._n_rollouts % self.eval_freq == 0:
            self.evaluate()
        self._n_rollouts += 1

    def _on_rollout_end(self) -> None:
        # A completed rollout is always followed by a policy update.
        self._updated_since_eval = True

    def _on_training_end(self) -> None:
        if self._updated_since_eval or not self.history:  # (a trainer without rollouts, BC, is measured at its end)
            self.evaluate()

    def evaluate(self) -> dict[str, float]:
        """Measure LBA now, log it under ``eval/lba_<agent>`` and append it to :attr:`history`."""
        scores = lba(
            self.model, self.obs, expert_actions=self.expert_actions, agent_layout=self.agent_layout, action_masks=self.action_masks
        )
        self._updated_since_eval = False
        entry = {"timesteps": int(self.num_timesteps), "wall_time": time.perf_counter() - self._start, **scores}
        self.history.append(entry)
        for agent, value in scores.items():
            self.logger.record(f"eval/lba_{agent}", value)
        if self.verbose > 0:
            shown = ", ".join(f"{a}={v:.3f}" for a, v in scores.items())
            print(f"LBA at {self.num_timesteps} steps ({entry['wall_time']:.1f} s): {shown}")
        return scores

    def reached(self, target: float) -> dict[str, Any] | None:
        """The first measurement at which every agent's LBA was at least ``target``, if any."""
        for entry in self.history:
            if all(entry[a] >= target for a in self.agent_layout.agents):
                return entry
        return None


class HeldOutDemoCallback(LBACallback):
    """Model selection without an oracle: LBA on held-out demonstrations, keeping the best policies.

    Before every ``eval_freq``-th rollout (i.e. on the policy the last update produced) and at the end of
    training it measures each agent's LBA on demonstrations that were kept out of training (split them off
    with :meth:`JointDemos.split_episodes`), records the discriminator's accuracy of the last round where the
    model logs one (``disc/acc``), and keeps a copy of the policy whose *worst* agent scores best (ties go to
    the later policy, trained longer). With ``restore_best`` the model ends training with that policy.

    :param held_out: demonstrations not used for training (their recorded action masks are used, if any)
    :param eval_freq: evaluate before every this many rollouts
    :param restore_best: load the best policy into the model when training ends
    :param verbose: print each measurement when > 0
    """

    def __init__(self, held_out: JointDemos, eval_freq: int = 1, restore_best: bool = True, verbose: int = 0) -> None:
        if not isinstance(held_out, JointDemos):
            raise TypeError(f"held_out must be JointDemos, got {type(held_out).__name__}")
        super().__init__(held_out.obs, held_out.acts, held_out.agent_layout, held_out.action_masks, eval_freq=eval_freq,
                         verbose=verbose)
        self.restore_best = restore_best
        self.best_score = -np.inf
        self.best_timesteps: int | None = None
        self.best_policy_state: dict[str, Any] | None = None
        self._last_disc_acc: float | None = None

    def _on_rollout_end(self) -> None:
        super()._on_rollout_end()
        # DecAIRL's round (discriminator steps, relabel) has just logged its accuracy; the logger is cleared at
        # the next dump, before the next measurement
        value = self.logger.name_to_value.get("disc/acc")
        self._last_disc_acc = None if value is None else float(value)

    def evaluate(self) -> dict[str, float]:
        """Measure held-out LBA (and read ``disc/acc``), keeping the policy if it is the best so far."""
        scores = super().evaluate()
        if self._last_disc_acc is not None:
            self.history[-1]["disc_acc"] = self._last_disc_acc
        score = min(scores.values())
        self.history[-1]["score"] = score
        if score >= self.best_score:
            self.best_score = score
            self.best_timesteps = int(self.num_timesteps)
            self.best_policy_state = copy.deepcopy(self.model.policy.state_dict())
        return scores

    def _on_training_end(self) -> None:
        super()._on_training_end()
        if self.restore_best and self.best_policy_state is not None:
            self.model.policy.load_state_dict(self.best_policy_state)
            if self.verbose > 0:
                print(f"kept the policy of step {self.best_timesteps} (held-out LBA of the worst agent {self.best_score:.3f})")
