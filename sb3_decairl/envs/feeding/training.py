"""The feeding domain's training settings: the robot's perception model in training, and DecAIRL's settings.

``DecAIRL("sb3_decairl/Feeding-v0", demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, **FEEDING_DEC_AIRL_CONFIG)
.learn(FEEDING_TIMESTEPS)`` is the package's feeding run. This module is its one copy: the benchmarks read it, and the
zoo entry of ``zoo_configs/dec_airl.yml`` is generated from it (:mod:`sb3_decairl.zoo_presets`). Measured results and what was tried are in the docs (docs/benchmarks.md, docs/notes/measurement_history.md) and
``benchmarks/results/feeding_deployed*.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from torch import nn

#: the feeding run's budget in env steps (the paper's, 4.1)
FEEDING_TIMESTEPS = 746_672
#: the demonstrations' file the zoo entry names (``benchmarks/train_feeding_dec_airl.py --record-only`` records it)
FEEDING_DEMOS_FILE = "feeding_demos.npz"

#: the robot's perception model in training (docs/design.md, 5.2): an offset per episode, uniform in +-0.15 on what
#: the robot perceives of the human (the paper's deployment offset of 0.1 lies inside it), and per-step noise
FEEDING_TRAINING_ENV_KWARGS: dict[str, Any] = {"perception_episode_offset": 0.15, "perception_noise": 0.01}

#: DecAIRL on feeding: 128x2 ReLU actors and critic with gSDE and an initial log standard deviation of -3.2 (the
#: actor whose BC warm start deploys best, benchmarks/feeding_bc_start.py), the paper's reward-net size, lr and
#: discounts (4.1), then what keeps the BC warm start through the adversarial rounds: observation statistics fitted to the demonstrations and fixed, standardized
#: generator rewards (the shaped reward f), an actor warm-up of 60k steps while the critic fits at 3e-4, then small
#: PPO steps (3e-5, target KL 0.02). Without the warm-up and the reward standardization the adversarial rounds wreck
#: the narrow warm-started policies within a few rounds. The 8 env copies run in 2 worker processes of 4 copies each
#: (``vec_env="subproc"``, :class:`~sb3_decairl.common.worker_vec_env.WorkerVecEnv`): the same transitions as in one
#: process for the same seed, the physics of one worker stepping while the other's runs on the second core.
FEEDING_DEC_AIRL_CONFIG: dict[str, Any] = {
    "n_envs": 8,
    "vec_env": "subproc",
    "n_workers": 2,
    "bc_epochs": 20,
    "bc_lr": 1e-3,
    "bc_coef": 1.0,  # the behaviour-cloning term through the adversarial rounds (it keeps the BC start)
    "normalize_obs": True,
    "freeze_obs_stats": True,
    "normalize_gen_reward": True,
    "gen_reward": "shaped",
    "actor_warmup_steps": 60_000,
    "warmup_learning_rate": 3e-4,
    "learning_rate": 3e-5,
    "target_kl": 0.02,
    "demo_batch_size": 1024,
    "n_disc_updates_per_round": 4,
    "disc_lr": 3e-4,
    "reward_hid_sizes": (256, 256),
    "n_steps": 256,
    "batch_size": 512,
    "n_epochs": 5,
    "gamma": 0.95,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "max_grad_norm": 0.5,
    "use_sde": True,
    "sde_sample_freq": 16,
    "policy_kwargs": {"net_arch": {"pi": [128, 128], "vf": [128, 128]}, "activation_fn": nn.ReLU,
                      "log_std_init": -3.2},
}


#: a *swing start*: the scripted expert's first robot action has joint 0 (the arm's base) at or below this, a start
#: it takes in about 3% of episodes and that a policy fitted to the demonstrations as recorded fails in most
SWING_START_JOINT0 = -0.9
#: how many times :func:`weigh_swing_starts` holds each of the :func:`swing_start_episodes`
FEEDING_SWING_START_REPEATS = 10


def swing_start_episodes(demos: Any) -> np.ndarray:
    """The ids of the feeding demonstrations' episodes that begin with a swing start (:data:`SWING_START_JOINT0`), read
    from each episode's first row: demonstrations as recorded (a subsample's first kept row need not be its start).

    :param demos: feeding demonstrations (a :class:`~sb3_decairl.demos.JointDemos`; read: ``episode_index``, ``acts``)
    """
    episode_index = np.asarray(demos.episode_index)
    starts = np.r_[0, np.flatnonzero(np.diff(episode_index) != 0) + 1]
    return np.unique(episode_index[starts][np.asarray(demos.acts)[starts, 0] <= SWING_START_JOINT0])


def weigh_swing_starts(demos: Any) -> Any:
    """The feeding recipe's demonstrations: ``demos`` with each of its :func:`swing_start_episodes` held
    :data:`FEEDING_SWING_START_REPEATS` times (:meth:`~sb3_decairl.demos.JointDemos.repeat_episodes`), the rows as
    recorded first. The feeding domain's ``demos_step``: ``sb3-decairl record --env feeding`` applies it (unless
    ``--as-recorded``). Apply it once, to demonstrations as recorded, and split held-out episodes before it.

    :param demos: feeding demonstrations as recorded (:class:`~sb3_decairl.demos.JointDemos`)
    :return: new demonstrations; ``demos`` is not changed
    """
    return demos.repeat_episodes(swing_start_episodes(demos), FEEDING_SWING_START_REPEATS)
