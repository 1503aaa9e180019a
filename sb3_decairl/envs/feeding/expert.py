"""A scripted joint expert for the feeding domain.

The robot part moves the spoon, level, along a straight line to the mouth with inverse kinematics,
slowing down near the mouth; the human part turns the head towards the spoon and leans in once the
spoon is close. It reads the simulator state (the pybullet client of the env it was built with) for
the inverse kinematics, so ``predict`` must be called on the observation the env has just returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pybullet as p

from sb3_decairl.envs.feeding import scene as fs
from sb3_decairl.envs.feeding.env import MAX_DELTA, FeedingEnv

#: fastest spoon motion the expert commands (m per env step) and its slow-down near the mouth
MAX_SPOON_STEP = 0.04
APPROACH_GAIN = 0.5
#: spoon origin goal relative to the mouth target: out along the approach (m) and down (m)
GOAL_BACKOFF = 0.005
GOAL_DROP = 0.01
#: the human leans (neck pitch, rad) when the spoon is this close (m)
LEAN_DISTANCE = 0.15
LEAN_ANGLE = 0.15
HUMAN_GAIN = 0.5
HUMAN_HOLD_DISTANCE = 0.05
NECK_TOP = np.array([0.0, 0.0, fs.TORSO_POS[2] + fs.TORSO_HALF_EXTENTS[2] + 0.08])


def unwrap_feeding_env(env: Any) -> FeedingEnv:
    """The :class:`FeedingEnv` inside ``env`` (itself, a ``JointEnv`` around it, or gymnasium wrappers)."""
    seen = 0
    while not isinstance(env, FeedingEnv):
        if seen > 20:
            break
        if hasattr(env, "parallel_env"):
            env = env.parallel_env
        elif hasattr(env, "env"):
            env = env.env
        elif getattr(env, "unwrapped", env) is not env:
            env = env.unwrapped
        else:
            break
        seen += 1
    if not isinstance(env, FeedingEnv):
        raise TypeError(
            f"expected a FeedingEnv, a JointEnv wrapping one or gymnasium wrappers around those, got {type(env).__name__}"
        )
    return env


class FeedingScriptedExpert:
    """Scripted joint policy for :class:`FeedingEnv` with SB3's ``predict`` interface.

    It reads the simulator state of the env(s) it was built with (inverse kinematics needs the pybullet
    client), and returns valid joint actions in ``[-1, 1]``: robot (7) then human (4).

    :param env: a ``FeedingEnv``, a ``JointEnv`` (or gymnasium wrappers) around one, or a sequence of
        those, one per row of a batched observation (e.g. ``DummyVecEnv.envs``)
    """

    def __init__(self, env: Any | Sequence[Any]) -> None:
        envs = list(env) if isinstance(env, (list, tuple)) else [env]
        if not envs:
            raise ValueError("FeedingScriptedExpert needs at least one env")
        self.envs = [unwrap_feeding_env(e) for e in envs]

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Joint actions for the current state of the env(s).

        :param observation: global observation ``[48]`` or ``[B, 48]`` (only its batch size is used)
        :param state: unused (no recurrent state)
        :param episode_start: unused
        :param deterministic: unused (the expert is deterministic)
        :return: ``([11] or [B, 11] float32 actions, None)``
        """
        obs = np.asarray(observation)
        batched = obs.ndim == 2
        n = obs.shape[0] if batched else 1
        if n != len(self.envs):
            raise ValueError(f"observation batch of {n} rows but the expert was built with {len(self.envs)} env(s)")
        actions = np.stack([self.joint_action(e) for e in self.envs]).astype(np.float32)
        return (actions if batched else actions[0]), None

    def joint_action(self, env: FeedingEnv) -> np.ndarray:
        """The expert's joint action (11) for the current state of ``env``."""
        return np.concatenate([self.robot_action(env), self.human_action(env)])

    def robot_action(self, env: FeedingEnv) -> np.ndarray:
        """Move the spoon, level, a bounded step along the line to its goal at the mouth."""
        scene = env.scene
        spoon, _ = env.spoon_pose()
        mouth = env.mouth_position()
        approach = self._approach_direction(mouth)
        goal = mouth - GOAL_BACKOFF * approach + np.array([0.0, 0.0, -GOAL_DROP])
        delta = goal - spoon
        distance = float(np.linalg.norm(delta))
        step = min(MAX_SPOON_STEP, APPROACH_GAIN * distance + 0.005)
        waypoint = goal if distance <= step else spoon + delta * (step / distance)
        yaw = float(np.arctan2(approach[1], approach[0]))
        orn = p.getQuaternionFromEuler((0.0, 0.0, yaw))
        q_des = fs.solve_spoon_ik(scene, tuple(waypoint), orn)
        q = np.array([s[0] for s in p.getJointStates(scene.robot, list(range(7)), physicsClientId=env.client)])
        return np.clip((q_des - q) / MAX_DELTA, -1.0, 1.0)

    def human_action(self, env: FeedingEnv) -> np.ndarray:
        """Turn the head towards the spoon, lean in when it is close, keep still at the mouth."""
        scene = env.scene
        spoon, _ = env.spoon_pose()
        q = np.array(
            [s[0] for s in p.getJointStates(scene.human, list(fs.HUMAN_HEAD_JOINTS), physicsClientId=env.client)]
        )
        distance = float(np.linalg.norm(spoon - env.mouth_position()))
        if distance < HUMAN_HOLD_DISTANCE:
            return np.zeros(4)
        d = spoon - NECK_TOP
        yaw = np.arctan2(d[1], d[0])
        pitch = np.arctan2(-d[2], np.linalg.norm(d[:2]))
        neck = LEAN_ANGLE if distance < LEAN_DISTANCE else 0.0
        target = np.clip(np.array([neck, pitch, 0.0, yaw]), scene.human_low, scene.human_high)
        return np.clip(HUMAN_GAIN * (target - q) / MAX_DELTA, -1.0, 1.0)

    @staticmethod
    def _approach_direction(mouth: np.ndarray) -> np.ndarray:
        """Horizontal unit vector from the robot base towards the mouth (the spoon's handle-to-bowl axis)."""
        d = mouth[:2] - np.array(fs.ROBOT_BASE_POS[:2])
        d = d / max(float(np.linalg.norm(d)), 1e-9)
        return np.array([d[0], d[1], 0.0])


def expert_for(venv: Any) -> FeedingScriptedExpert:
    """The feeding domain's expert (``sb3_decairl.envs.domains``) for the copies of ``venv``, a ``DummyVecEnv`` (it
    reads their simulators)."""
    return FeedingScriptedExpert(venv.envs)
