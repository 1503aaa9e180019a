"""Cooperative feeding (paper section 4.1) as a PettingZoo parallel env on stock pybullet.

A KUKA iiwa holding a spoon with 8 food spheres feeds a seated human who can move the head (4 joints).
Both agents act every step and share one reward; see :class:`FeedingEnv` for the exact observation,
action and reward definitions and :mod:`sb3_decairl.envs.feeding.scene` for the scene.
``gymnasium.make("sb3_decairl/Feeding-v0")`` gives the joint env (:func:`make_joint_feeding_env`).
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo.utils.env import ParallelEnv

from sb3_decairl.common.env_rules import AgentViewRules, PerceptionRule, TrueStateRule
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.feeding import scene as fs

AGENTS = ("robot", "human")
N_SUBSTEPS = 5
MAX_DELTA = 0.25  # rad per env step at |action| = 1
ROBOT_GAIN, ROBOT_FORCE = 0.05, 200.0
HUMAN_GAIN, HUMAN_FORCE = 0.05, 50.0
SETTLE_SUBSTEPS = 15
MOUTH_CONTACT_RADIUS = 0.05
FOOD_MOUTH_RADIUS = 0.03
SPILL_DISTANCE = 0.1
HIGH_PRESSURE = 10.0
HEAD_START_RANGE = np.deg2rad(30.0)
#: nominal start of the spoon: the mouth at zero head angles plus this offset (m), jittered at reset
SPOON_START_OFFSET = (0.2, 0.25, 0.0)
SPOON_START_JITTER = 0.03
SPOON_START_YAW_JITTER = 0.1
NOMINAL_MOUTH = (0.10, 0.0, 1.135)

# reward weights (assistive-gym feeding)
W_DISTANCE, W_ACTION, W_EE_SPEED, W_FORCE, W_HIGH_PRESSURE = 1.0, 0.01, 0.25, 0.01, 0.05
FOOD_EATEN_REWARD, FOOD_SPILLED_PENALTY, FOOD_HIT_PENALTY = 20.0, 5.0, 1.0

ACTIVE, EATEN, SPILLED, HIT = 0, 1, 2, 3

#: render cameras: (target, distance, yaw, pitch); a target of None follows the mouth
CAMERAS = {"scene": ((0.45, 0.15, 0.95), 1.6, 50, -20), "close": (None, 0.7, 150, -25)}

#: indices of the robot's observation that describe the human (offset by ``perception_offset``)
ROBOT_PERCEIVED_HUMAN = slice(17, 25)
#: where the human's own observation holds the same quantities (head position and orientation, spoon force)
HUMAN_OWN_HEAD, HUMAN_OWN_SPOON_FORCE = slice(14, 21), 22
ROBOT_OBS_DIM = 25


def feeding_true_state(global_obs: np.ndarray) -> np.ndarray:
    """The true global state behind a joint observation whose robot part went through the perception model.

    What the robot perceives of the human (its entries 17-24) is, unperturbed, the human's own head pose and the
    spoon force in the human's observation, so the true state is the observation with those copied back.

    :param global_obs: joint observations ``[..., 48]`` (robot's 25 entries, then the human's 23)
    :return: a copy with the robot's perceived human replaced by the true values
    """
    obs = np.array(global_obs, dtype=np.float32, copy=True)
    human = obs[..., ROBOT_OBS_DIM:]
    obs[..., ROBOT_PERCEIVED_HUMAN.start : ROBOT_PERCEIVED_HUMAN.start + 7] = human[..., HUMAN_OWN_HEAD]
    obs[..., ROBOT_PERCEIVED_HUMAN.stop - 1] = human[..., HUMAN_OWN_SPOON_FORCE]
    return obs


def feeding_robot_view(global_obs: np.ndarray) -> np.ndarray:
    """The global state as the robot perceives it: the human's own head pose and spoon force (in the human's slice)
    replaced by what the robot perceives of them (its entries 17-24). The inverse of :func:`feeding_true_state`.

    An actor that reads the global state (the MMDP ablation, MA-AIRL, Co-GAIL) would otherwise read the human's true
    head from the human's slice at deployment, which a robot beside a person cannot (docs/design.md, "Domains").

    :param global_obs: joint observations ``[..., 48]`` whose robot part went through the perception model
    :return: a copy with the human's head pose and spoon force as the robot perceives them
    """
    obs = np.array(global_obs, dtype=np.float32, copy=True)
    human = obs[..., ROBOT_OBS_DIM:]
    human[..., HUMAN_OWN_HEAD] = obs[..., ROBOT_PERCEIVED_HUMAN.start : ROBOT_PERCEIVED_HUMAN.start + 7]
    human[..., HUMAN_OWN_SPOON_FORCE] = obs[..., ROBOT_PERCEIVED_HUMAN.stop - 1]
    return obs


@dataclass
class ContactSummary:
    """Robot/spoon contacts with the human after one env step.

    :param mouth_force: summed normal force of spoon points at the mouth (N)
    :param adverse_force: summed normal force of all other robot or spoon points on the human (N)
    :param robot_force: summed normal force of robot links on the human (N)
    :param spoon_force: summed normal force of the spoon on the human (N)
    :param mouth: whether any point is a mouth contact
    :param adverse: whether any point is adverse
    """

    mouth_force: float = 0.0
    adverse_force: float = 0.0
    robot_force: float = 0.0
    spoon_force: float = 0.0
    mouth: bool = False
    adverse: bool = False


def has_display() -> bool:
    """Whether pybullet's GUI can open here (an X display on Linux; always on Windows and macOS)."""
    return bool(os.environ.get("DISPLAY")) or os.name == "nt" or sys.platform == "darwin"


def available_render_modes() -> list[str]:
    """The render modes that work on this machine: ``"rgb_array"`` always, ``"human"`` with a display."""
    return ["rgb_array", "human"] if has_display() else ["rgb_array"]


def _box(low: list[float], high: list[float]) -> spaces.Box:
    return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)


def _obs_space(n_joints: int, n_forces: int) -> spaces.Box:
    pos, quat, joint, force = 5.0, 1.5, np.pi, 1000.0
    low = [-pos] * 3 + [-quat] * 4 + [-pos] * 3 + [-joint] * n_joints + [-pos] * 3 + [-quat] * 4 + [-force] * n_forces
    return _box(low, [-x for x in low])


class FeedingEnv(ParallelEnv, TrueStateRule, PerceptionRule, AgentViewRules):
    """The two-agent feeding Dec-MDP (agents ``["robot", "human"]``), a PettingZoo ``ParallelEnv``.

    Physics: dt 0.02 s, 5 substeps per env step (0.1 s), world gravity 0 with gravity applied to the
    food in the world frame each substep. Actions are ``float32`` Boxes in ``[-1, 1]`` (robot 7, human 4):
    each joint's position-control target becomes ``clip(q + 0.25 a, limits)`` for the step (``q`` the
    measured angle). Human limits (deg): neck pitch [-10, 20], head pitch [-50, 50], head roll [-34, 34],
    head yaw [-70, 70].

    Observations (``float32``; positions in m in the world frame, quaternions ``(x, y, z, w)``):

    - robot (25): spoon position (3), spoon orientation (4), spoon position minus mouth target (3),
      7 robot joint angles, head position (3), head orientation (4), spoon force on the human (1);
    - human (23): spoon position (3), spoon orientation (4), spoon minus mouth (3), 4 head joint angles,
      head position (3), head orientation (4), robot force on the human (1), spoon force on the human (1).

    Bounds: positions and spoon-minus-mouth +-5, quaternion entries +-1.5, joint angles +-pi,
    forces +-1000 N; observations are clipped into them.

    Reward (shared): ``-|spoon - mouth| - 0.01 |a| + 20 n_eaten - 5 n_spilled - 1 n_hit - 0.25 v_ee
    - 0.01 (F_robot + F_spoon) - 0.05 F_spoon [F_spoon >= 10 N] - sum of the speeds of food entering the
    mouth``, ``a`` the joint action (11). A food is eaten when its centre comes within 3 cm of the mouth
    target, spilled when no spoon point is within 10 cm, and hits the body when it touches the human;
    each of these removes it from the scene. The episode terminates when all 8 foods are eaten and is
    truncated after ``max_steps`` (200) steps.

    Contacts (after the substeps, last substep only): a spoon point on the head link within 5 cm of the
    mouth target is a mouth contact; every other robot or spoon point on the human is adverse.

    Reset: neck pitch 0 and head pitch, roll, yaw uniform in +-30 deg (clamped to the limits); the spoon
    is placed by IK, level, at ``(0.30, 0.25, 1.135)`` (the zero-pose mouth plus ``SPOON_START_OFFSET``)
    plus a uniform +-3 cm jitter per axis, its handle along the line from the robot base, with a
    uniform +-0.1 rad yaw jitter; the food settles in the spoon for 15 substeps.

    :param render_mode: ``None``, ``"rgb_array"`` (``(render_height, render_width, 3)`` uint8 from the
        headless TinyRenderer, ``(240, 320, 3)`` by default) or ``"human"`` (pybullet GUI; needs a display).
        An instance's ``metadata["render_modes"]`` lists ``"human"`` only where a display is available, so
        gymnasium's ``check_env`` (which tries every declared mode) passes on a headless machine.
    :param perception_offset: added to what the robot perceives of the human: entries 17-24 of the
        robot's observation (head position, head orientation, spoon force). 0.1 in the paper's
        deployment test. The human's observation and the reward are unaffected.
    :param perception_episode_offset: the robot's perception model, part 1: at each reset an offset is drawn
        uniformly in ``[-x, x]`` for each of entries 17-24 and added to them for the whole episode (a miscalibrated
        camera or head tracker). 0 (the default) draws nothing, so seeded episodes are those of an env without it.
    :param perception_noise: the perception model, part 2: the standard deviation of Gaussian noise drawn anew at
        every step for entries 17-24. Training with both (the feeding training config) exposes the robot's actor to
        the perturbed view it meets at deployment. With either on, the robot's info holds the unperturbed
        observation as ``"true_observation"``.
    :param max_steps: episode length before truncation
    :param num_solver_iterations: pybullet constraint solver iterations (10 keeps the food in a still
        spoon and costs less than the default 50)
    :param render_width: image width of ``"rgb_array"`` renders
    :param render_height: image height of ``"rgb_array"`` renders
    :param render_camera: ``"scene"`` (the whole scene, default) or ``"close"`` (the head and the spoon, from the side:
        what a person judges a feeding by)
    """

    metadata = {"name": "feeding_v0", "render_modes": ["rgb_array", "human"], "render_fps": 10, "is_parallelizable": True}

    def __init__(
        self,
        render_mode: str | None = None,
        perception_offset: float = 0.0,
        perception_episode_offset: float = 0.0,
        perception_noise: float = 0.0,
        max_steps: int = 200,
        num_solver_iterations: int = 10,
        render_width: int = 320,
        render_height: int = 240,
        render_camera: str = "scene",
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        if render_camera not in CAMERAS:
            raise ValueError(f"render_camera must be one of {sorted(CAMERAS)}, got {render_camera!r}")
        self.render_camera = render_camera
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_modes": available_render_modes()}
        self.perception_offset = float(perception_offset)
        for name, value in (("perception_episode_offset", perception_episode_offset), ("perception_noise", perception_noise)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        self.perception_episode_offset = float(perception_episode_offset)
        self.perception_noise = float(perception_noise)
        self._episode_perception_offset = np.zeros(ROBOT_PERCEIVED_HUMAN.stop - ROBOT_PERCEIVED_HUMAN.start)
        perturbed = self._perception_model_on or self.perception_offset != 0.0
        # The rules of sb3_decairl.common.env_rules, offered only where the robot's perception is perturbed (None / {}
        # without: the robot perceives the human as it is).
        #: the true state behind a perturbed joint observation (DecAIRL's discriminator judges it)
        self.true_state_rule = feeding_true_state if perturbed else None
        #: the perception model on true joint observations (DecAIRL's BC warm start fits the robot on them)
        self.perception_rule = self.perceive if perturbed else None
        #: agent -> the global state as that agent perceives it, for actors that read the global state at deployment
        #: (:class:`~sb3_decairl.evaluation.perceived_views.ActorsOnPerceivedStates`)
        self.agent_view_rules = {"robot": feeding_robot_view} if perturbed else {}
        self.max_steps = int(max_steps)
        self.render_width = int(render_width)
        self.render_height = int(render_height)
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._client = self._connect(render_mode)
        self.scene = fs.build_scene(self._client, num_solver_iterations)
        self._np_random, _ = seeding.np_random(None)
        self._steps = 0
        self._food_status = np.zeros(fs.N_FOOD, dtype=np.int64)
        self._contacts = ContactSummary()
        self._robot_q = np.zeros(7)
        self._human_q = np.zeros(4)

    # ------------------------------------------------------------------ spaces
    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        """Local observation space of ``agent`` (robot 25, human 23)."""
        self._check_agent(agent)
        return _obs_space(7, 1) if agent == "robot" else _obs_space(4, 2)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Box:
        """Action space of ``agent``: ``Box(-1, 1, (7,))`` robot, ``Box(-1, 1, (4,))`` human."""
        self._check_agent(agent)
        return spaces.Box(-1.0, 1.0, (7 if agent == "robot" else 4,), dtype=np.float32)

    def _check_agent(self, agent: str) -> None:
        if agent not in AGENTS:
            raise ValueError(f"unknown agent {agent!r}; agents are {list(AGENTS)}")

    # ------------------------------------------------------------------ PettingZoo API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
            for i, agent in enumerate(AGENTS):
                self.action_space(agent).seed(seed + i)
        self.agents = list(AGENTS)
        self._steps = 0
        self._food_status[:] = ACTIVE
        self._contacts = ContactSummary()
        self._drop_contact_caches()
        self._reset_human()
        self._reset_robot()
        self._place_food_in_spoon()
        for _ in range(SETTLE_SUBSTEPS):
            self._substep()
        self._read_joints()
        if self.perception_episode_offset > 0:
            width = self._episode_perception_offset.size
            self._episode_perception_offset = self._np_random.uniform(-1.0, 1.0, width) * self.perception_episode_offset
        info = self._info(self._reward_terms(np.zeros(11), 0, 0, 0, 0.0), 0.0)
        obs = self._observations()
        return obs, self._agent_infos(info, self.agents)

    def step(
        self, actions: dict[str, np.ndarray]
    ) -> tuple[
        dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]
    ]:
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() before step()")
        robot_a = self._agent_action(actions, "robot")
        human_a = self._agent_action(actions, "human")
        self._set_targets(robot_a, human_a)
        for _ in range(N_SUBSTEPS):
            self._substep()
        self._steps += 1
        self._read_joints()
        self._contacts = self._classify_contacts()
        eaten, spilled, hit, entry_speed = self._update_food()
        terms = self._reward_terms(np.concatenate([robot_a, human_a]), eaten, spilled, hit, entry_speed)
        reward = float(sum(terms.values()))
        terminated = bool(np.all(self._food_status == EATEN))
        truncated = self._steps >= self.max_steps and not terminated
        info = self._info(terms, reward)
        agents = list(self.agents)
        obs = self._observations()
        if terminated or truncated:
            self.agents = []
        return (
            obs,
            {a: reward for a in agents},
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            self._agent_infos(info, agents),
        )

    def perceive(self, global_obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The perception model on a batch of true joint observations: each row's perceived human gets an offset drawn
        as at a reset, this step's noise and the fixed ``perception_offset`` (rows stand for independent episodes).

        :param global_obs: true joint observations ``[B, 48]``
        :param rng: the generator of the draws
        :return: the joint observations as the robot would perceive them (clipped to its observation space)
        """
        obs = np.array(global_obs, dtype=np.float32, copy=True).reshape(-1, global_obs.shape[-1])
        width = ROBOT_PERCEIVED_HUMAN.stop - ROBOT_PERCEIVED_HUMAN.start
        delta = np.full((len(obs), width), self.perception_offset)
        if self.perception_episode_offset > 0:
            delta += rng.uniform(-1.0, 1.0, delta.shape) * self.perception_episode_offset
        if self.perception_noise > 0:
            delta += rng.normal(0.0, self.perception_noise, delta.shape)
        space = self.observation_space("robot")
        robot = obs[:, :ROBOT_OBS_DIM]
        robot[:, ROBOT_PERCEIVED_HUMAN] += delta.astype(np.float32)
        obs[:, :ROBOT_OBS_DIM] = np.clip(robot, space.low, space.high)
        return obs.reshape(global_obs.shape)

    def _agent_infos(self, info: dict[str, Any], agents: list[str]) -> dict[str, dict[str, Any]]:
        """Each agent's copy of the step's info; with the perception model on, the robot's also holds its
        unperturbed observation (what the discriminator and the evaluation may use as the true state)."""
        infos = {a: dict(info) for a in agents}
        if "robot" in infos and self._perception_model_on:
            infos["robot"]["true_observation"] = self._true_robot_observation
        return infos

    @property
    def _perception_model_on(self) -> bool:
        return self.perception_episode_offset > 0 or self.perception_noise > 0

    def render(self) -> np.ndarray | None:
        """An RGB frame ``(render_height, render_width, 3)`` uint8 (``"rgb_array"``); ``None`` otherwise."""
        if self.render_mode != "rgb_array":
            return None
        target, distance, yaw, pitch = CAMERAS[self.render_camera]
        if target is None:  # the close camera looks at the mouth, wherever the head turned it
            target = tuple(self.mouth_position())
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=target, distance=distance, yaw=yaw, pitch=pitch, roll=0, upAxisIndex=2,
            physicsClientId=self._client,
        )
        proj = p.computeProjectionMatrixFOV(
            fov=60, aspect=self.render_width / self.render_height, nearVal=0.05, farVal=5.0, physicsClientId=self._client
        )
        _, _, rgba, _, _ = p.getCameraImage(
            self.render_width, self.render_height, view, proj, renderer=p.ER_TINY_RENDERER,
            physicsClientId=self._client,
        )
        frame = np.asarray(rgba, dtype=np.uint8).reshape(self.render_height, self.render_width, 4)
        return frame[:, :, :3].copy()

    def close(self) -> None:
        """Disconnect the physics client (safe to call twice)."""
        if self._client is not None and p.isConnected(self._client):
            p.disconnect(self._client)
        self._client = None

    def state(self) -> np.ndarray:
        """The global state: the robot's and the human's observations concatenated (48)."""
        obs = self._observations()
        return np.concatenate([obs[a] for a in AGENTS])

    # ------------------------------------------------------------------ helpers for experts and tests
    @property
    def client(self) -> int:
        """The pybullet physics client id of this env."""
        if self._client is None:
            raise RuntimeError("the env is closed")
        return self._client

    def mouth_position(self) -> np.ndarray:
        """The mouth target in the world (m)."""
        return fs.mouth_position(self.scene)

    def spoon_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The spoon's position and quaternion in the world."""
        pos, orn = fs.spoon_pose(self.scene)
        return np.array(pos), np.array(orn)

    def set_robot_joint_angles(self, q: np.ndarray) -> None:
        """Teleport the robot (and the spoon it holds) to joint angles ``q``; the motors hold them."""
        q = np.clip(np.asarray(q, dtype=float).reshape(7), self.scene.robot_low, self.scene.robot_high)
        for j, angle in enumerate(q):
            p.resetJointState(self.scene.robot, j, angle, 0.0, physicsClientId=self._client)
        pos, orn = fs.spoon_pose_from_robot(self.scene)
        p.resetBasePositionAndOrientation(self.scene.spoon, pos, orn, physicsClientId=self._client)
        p.resetBaseVelocity(self.scene.spoon, (0, 0, 0), (0, 0, 0), physicsClientId=self._client)
        self._hold_robot(q)
        self._robot_q = q

    def set_human_joint_angles(self, q: np.ndarray) -> None:
        """Teleport the human's head joints to ``q`` (clamped to the limits); the motors hold them."""
        q = np.clip(np.asarray(q, dtype=float).reshape(4), self.scene.human_low, self.scene.human_high)
        for j, angle in zip(fs.HUMAN_HEAD_JOINTS, q):
            p.resetJointState(self.scene.human, j, angle, 0.0, physicsClientId=self._client)
        self._hold_human(q)
        self._human_q = q

    def place_spoon(self, pos: np.ndarray, orn: np.ndarray, iterations: int = 10, carry_food: bool = True) -> None:
        """Teleport the robot so that the spoon is at ``(pos, orn)`` (iterated IK).

        :param pos: spoon position (bowl floor centre) in the world
        :param orn: spoon quaternion ``(x, y, z, w)``
        :param iterations: IK solves, each from the pose the previous one reached
        :param carry_food: move the active food with the spoon, keeping its pose relative to the spoon
        """
        spoon_pos, spoon_orn = fs.spoon_pose(self.scene)
        inverse = p.invertTransform(spoon_pos, spoon_orn)
        active = [i for i in range(fs.N_FOOD) if self._food_status[i] == ACTIVE] if carry_food else []
        local = {i: p.multiplyTransforms(*inverse, *self._food_pose(i))[0] for i in active}
        for _ in range(iterations):
            self.set_robot_joint_angles(fs.solve_spoon_ik(self.scene, tuple(pos), tuple(orn)))
        spoon_pos, spoon_orn = fs.spoon_pose(self.scene)
        for i, rel in local.items():
            self.teleport_food(i, np.array(p.multiplyTransforms(spoon_pos, spoon_orn, rel, (0, 0, 0, 1))[0]))

    def _food_pose(self, index: int) -> tuple[tuple, tuple]:
        return p.getBasePositionAndOrientation(self.scene.foods[index], physicsClientId=self._client)

    def teleport_food(self, index: int, pos: np.ndarray) -> None:
        """Test hook: move food ``index`` (still active) to world position ``pos``, at rest."""
        food = self.scene.foods[index]
        p.resetBasePositionAndOrientation(food, tuple(pos), (0, 0, 0, 1), physicsClientId=self._client)
        p.resetBaseVelocity(food, (0, 0, 0), (0, 0, 0), physicsClientId=self._client)

    @property
    def food_status(self) -> np.ndarray:
        """Per food: 0 active, 1 eaten, 2 spilled, 3 hit the body (a copy)."""
        return self._food_status.copy()

    # ------------------------------------------------------------------ internals: connection and reset
    @staticmethod
    def _connect(render_mode: str | None) -> int:
        if render_mode == "human":
            if not has_display():
                raise RuntimeError('render_mode="human" needs a display (DISPLAY is not set); use "rgb_array" instead')
            client = p.connect(p.GUI)
        else:
            client = p.connect(p.DIRECT)
        if client < 0:
            raise RuntimeError(f"could not connect to pybullet (render_mode={render_mode!r})")
        return client

    def _reset_human(self) -> None:
        q = np.zeros(4)
        q[1:] = self._np_random.uniform(-HEAD_START_RANGE, HEAD_START_RANGE, size=3)
        self.set_human_joint_angles(q)

    def _reset_robot(self) -> None:
        jitter = self._np_random.uniform(-SPOON_START_JITTER, SPOON_START_JITTER, size=3)
        pos = np.array(NOMINAL_MOUTH) + np.array(SPOON_START_OFFSET) + jitter
        base = np.array(fs.ROBOT_BASE_POS)
        yaw = np.arctan2(pos[1] - base[1], pos[0] - base[0])
        yaw += self._np_random.uniform(-SPOON_START_YAW_JITTER, SPOON_START_YAW_JITTER)
        self.set_robot_joint_angles(np.array(fs.ROBOT_REST_POSE))
        self.place_spoon(pos, np.array(p.getQuaternionFromEuler((0.0, 0.0, yaw))), carry_food=False)

    def _drop_contact_caches(self) -> None:
        """Separate every pair of bodies for one substep, so no contact manifold survives the reset.

        Bullet keeps contact manifolds in an order that depends on the history of the episode; the
        solver's result depends on that order. Emptying them makes a seeded reset repeat exactly.
        """
        scene = self.scene
        self._park_all_food()
        p.changeConstraint(scene.spoon_constraint, maxForce=0.0, physicsClientId=self._client)
        p.resetBasePositionAndOrientation(scene.spoon, fs.SPOON_PARKING, (0, 0, 0, 1), physicsClientId=self._client)
        p.resetBaseVelocity(scene.spoon, (0, 0, 0), (0, 0, 0), physicsClientId=self._client)
        for j in range(7):
            p.resetJointState(scene.robot, j, 0.0, 0.0, physicsClientId=self._client)
        for j in fs.HUMAN_HEAD_JOINTS:
            p.resetJointState(scene.human, j, 0.0, 0.0, physicsClientId=self._client)
        p.stepSimulation(physicsClientId=self._client)
        p.changeConstraint(scene.spoon_constraint, maxForce=fs.SPOON_MAX_FORCE, physicsClientId=self._client)

    def _park_all_food(self) -> None:
        for i in range(fs.N_FOOD):
            self._park_food(i)

    def _park_food(self, index: int) -> None:
        x, y, z = fs.FOOD_PARKING
        self.teleport_food(index, np.array((x + 0.5 * index, y, z)))

    def _place_food_in_spoon(self) -> None:
        pos, orn = fs.spoon_pose(self.scene)
        for i, local in enumerate(fs.food_local_positions()):
            world = p.multiplyTransforms(pos, orn, tuple(local), (0, 0, 0, 1))[0]
            self.teleport_food(i, np.array(world))

    # ------------------------------------------------------------------ internals: control and physics
    def _agent_action(self, actions: dict[str, np.ndarray], agent: str) -> np.ndarray:
        dim = self.action_space(agent).shape[0]
        if agent not in actions or actions[agent] is None:
            return np.zeros(dim)
        action = np.asarray(actions[agent], dtype=float)
        if action.shape != (dim,):
            raise ValueError(f"action of agent {agent!r} must have shape ({dim},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action of agent {agent!r} must be finite, got {action}")
        return np.clip(action, -1.0, 1.0)

    def _set_targets(self, robot_a: np.ndarray, human_a: np.ndarray) -> None:
        robot_target = np.clip(self._robot_q + MAX_DELTA * robot_a, self.scene.robot_low, self.scene.robot_high)
        human_target = np.clip(self._human_q + MAX_DELTA * human_a, self.scene.human_low, self.scene.human_high)
        self._hold_robot(robot_target)
        self._hold_human(human_target)

    def _hold_robot(self, target: np.ndarray) -> None:
        p.setJointMotorControlArray(
            self.scene.robot, list(range(7)), p.POSITION_CONTROL, targetPositions=list(target),
            positionGains=[ROBOT_GAIN] * 7, forces=[ROBOT_FORCE] * 7, physicsClientId=self._client,
        )

    def _hold_human(self, target: np.ndarray) -> None:
        p.setJointMotorControlArray(
            self.scene.human, list(fs.HUMAN_HEAD_JOINTS), p.POSITION_CONTROL, targetPositions=list(target),
            positionGains=[HUMAN_GAIN] * 4, forces=[HUMAN_FORCE] * 4, physicsClientId=self._client,
        )

    def _substep(self) -> None:
        weight = (0.0, 0.0, -fs.FOOD_MASS * fs.GRAVITY)
        for food, status in zip(self.scene.foods, self._food_status):
            if status == ACTIVE:
                pos = p.getBasePositionAndOrientation(food, physicsClientId=self._client)[0]
                p.applyExternalForce(food, -1, weight, pos, p.WORLD_FRAME, physicsClientId=self._client)
        p.stepSimulation(physicsClientId=self._client)

    def _read_joints(self) -> None:
        robot = p.getJointStates(self.scene.robot, list(range(7)), physicsClientId=self._client)
        human = p.getJointStates(self.scene.human, list(fs.HUMAN_HEAD_JOINTS), physicsClientId=self._client)
        self._robot_q = np.array([s[0] for s in robot])
        self._human_q = np.array([s[0] for s in human])

    # ------------------------------------------------------------------ internals: contacts, food, reward
    def _classify_contacts(self) -> ContactSummary:
        summary = ContactSummary()
        mouth = self.mouth_position()
        for point in p.getContactPoints(self.scene.robot, self.scene.human, physicsClientId=self._client):
            if _touching(point):
                summary.robot_force += point[9]
                summary.adverse_force += point[9]
                summary.adverse = True
        for point in p.getContactPoints(self.scene.spoon, self.scene.human, physicsClientId=self._client):
            if not _touching(point):
                continue
            summary.spoon_force += point[9]
            at_mouth = point[4] == fs.HEAD_LINK and np.linalg.norm(np.array(point[6]) - mouth) < MOUTH_CONTACT_RADIUS
            if at_mouth:
                summary.mouth_force += point[9]
                summary.mouth = True
            else:
                summary.adverse_force += point[9]
                summary.adverse = True
        return summary

    def _update_food(self) -> tuple[int, int, int, float]:
        """Resolve active food: eaten, then hit the body, then spilled; return the counts and entry speed."""
        mouth = self.mouth_position()
        spoon = np.array(fs.spoon_pose(self.scene)[0])
        eaten = spilled = hit = 0
        entry_speed = 0.0
        for i, food in enumerate(self.scene.foods):
            if self._food_status[i] != ACTIVE:
                continue
            pos = np.array(p.getBasePositionAndOrientation(food, physicsClientId=self._client)[0])
            if np.linalg.norm(pos - mouth) < FOOD_MOUTH_RADIUS:
                entry_speed += float(np.linalg.norm(p.getBaseVelocity(food, physicsClientId=self._client)[0]))
                self._food_status[i] = EATEN
                eaten += 1
            elif p.getContactPoints(food, self.scene.human, physicsClientId=self._client):
                self._food_status[i] = HIT
                hit += 1
            elif self._is_spilled(food, pos, spoon):
                self._food_status[i] = SPILLED
                spilled += 1
            else:
                continue
            self._park_food(i)
        return eaten, spilled, hit, entry_speed

    def _is_spilled(self, food: int, pos: np.ndarray, spoon: np.ndarray) -> bool:
        """No spoon point within 10 cm of the food (the spoon origin lies on its surface: a cheap bound first)."""
        if np.linalg.norm(pos - spoon) < SPILL_DISTANCE:
            return False
        return not p.getClosestPoints(food, self.scene.spoon, SPILL_DISTANCE, physicsClientId=self._client)

    def _reward_terms(self, action: np.ndarray, eaten: int, spilled: int, hit: int, entry_speed: float) -> dict[str, float]:
        spoon = np.array(fs.spoon_pose(self.scene)[0])
        distance = float(np.linalg.norm(spoon - self.mouth_position()))
        ee_velocity = p.getLinkState(
            self.scene.robot, fs.ROBOT_EE_LINK, computeLinkVelocity=1, physicsClientId=self._client
        )[6]
        c = self._contacts
        high_pressure = c.spoon_force if c.spoon_force >= HIGH_PRESSURE else 0.0
        return {
            "distance": -W_DISTANCE * distance,
            "action": -W_ACTION * float(np.linalg.norm(action)),
            "food": FOOD_EATEN_REWARD * eaten - FOOD_SPILLED_PENALTY * spilled,
            "food_hit": -FOOD_HIT_PENALTY * hit,
            "ee_speed": -W_EE_SPEED * float(np.linalg.norm(ee_velocity)),
            "force": -W_FORCE * (c.robot_force + c.spoon_force),
            "high_pressure": -W_HIGH_PRESSURE * high_pressure,
            "food_entry_speed": -entry_speed,
        }

    def _info(self, terms: dict[str, float], reward: float) -> dict[str, Any]:
        c = self._contacts
        return {
            "mouth_contact": c.mouth,
            "adverse_contact": c.adverse,
            "adverse": c.adverse,
            "mouth_force": c.mouth_force,
            "adverse_force": c.adverse_force,
            "food_eaten": int(np.sum(self._food_status == EATEN)),
            "food_spilled": int(np.sum(self._food_status == SPILLED)),
            "food_hit_body": int(np.sum(self._food_status == HIT)),
            "reward_terms": dict(terms),
            "reward": reward,
            "step": self._steps,
        }

    # ------------------------------------------------------------------ internals: observations
    def _observations(self) -> dict[str, np.ndarray]:
        spoon_pos, spoon_orn = fs.spoon_pose(self.scene)
        head_pos, head_orn = fs.head_pose(self.scene)
        to_mouth = np.array(spoon_pos) - self.mouth_position()
        shared = np.concatenate([spoon_pos, spoon_orn, to_mouth])
        head = np.concatenate([head_pos, head_orn])
        c = self._contacts
        robot = np.concatenate([shared, self._robot_q, head, [c.spoon_force]])
        if self._perception_model_on:
            self._true_robot_observation = self._clip("robot", robot)
            robot[ROBOT_PERCEIVED_HUMAN] += self._episode_perception_offset
            if self.perception_noise > 0:
                robot[ROBOT_PERCEIVED_HUMAN] += self._np_random.normal(0.0, self.perception_noise, self._episode_perception_offset.size)
        robot[ROBOT_PERCEIVED_HUMAN] += self.perception_offset
        human = np.concatenate([shared, self._human_q, head, [c.robot_force, c.spoon_force]])
        return {"robot": self._clip("robot", robot), "human": self._clip("human", human)}

    def _clip(self, agent: str, obs: np.ndarray) -> np.ndarray:
        space = self.observation_space(agent)
        return np.clip(obs.astype(np.float32), space.low, space.high)


def _touching(point: tuple) -> bool:
    """A reported contact point counts when it carries force or the bodies touch or overlap."""
    return point[9] > 0.0 or point[8] <= 0.0


def make_joint_feeding_env(**kwargs: Any) -> JointEnv:
    """The joint (single gymnasium env) view of :class:`FeedingEnv`; ``kwargs`` go to ``FeedingEnv``.

    :return: ``JointEnv(FeedingEnv(**kwargs))``: observation Box(48), action Box(11) (robot first)
    """
    return JointEnv(FeedingEnv(**kwargs))
