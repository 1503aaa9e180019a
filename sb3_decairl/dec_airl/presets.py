"""Named sets of DecAIRL settings, each a plain dict to pass as keyword arguments: ``DecAIRL(env, demos, **PRESET)``.

The package defaults favour the policies (a strong behaviour-cloning pull); :data:`REWARD_LEARNING_CONFIG` trades a
little of that for a learned reward that ranks the expert's actions first and trains a fresh learner on more tasks.
What each preset gives, task by task and seed by seed, is measured by ``benchmarks/reward_suite.py`` (the docs'
benchmark page, "The learned reward"); check a reward on a task of your own before trusting it
(``sb3_decairl.evaluation.reward_quality``).
"""

from __future__ import annotations

from typing import Any

__all__ = ["REWARD_LEARNING_CONFIG"]

#: settings for learning the reward as well as the policies: the discriminator updated 8 times per round on 256
#: expert rows and 256 rollout rows each (4 times the steps of the defaults on the same number of rows), half of
#: each rollout batch's joint actions drawn uniformly (``uniform_negatives``: ``f`` is trained on actions the
#: sharpened policy no longer takes), and a behaviour-cloning weight of 3 that keeps the policies where the stronger
#: discriminator would pull them off
REWARD_LEARNING_CONFIG: dict[str, Any] = {
    "n_disc_updates_per_round": 8,
    "demo_batch_size": 256,
    "bc_coef": 3.0,
    "uniform_negatives": 0.5,
}
