"""Small two-agent Dec-MDPs with scripted experts: the suite of ``benchmarks/defaults_suite.py``.

Every env is a PettingZoo ``ParallelEnv`` with agents ``"robot"`` and ``"human"``, one common team reward, and a
local observation per agent (``Box`` float32 in a bounded range; the two local observations side by side are the
global state). Each env is seeded through a gymnasium ``np_random`` from ``reset(seed=...)`` and reports its adverse
interactions per step as ``info[agent]["adverse"]`` (an int, the same in both agents' infos), which
``sb3_decairl.evaluation.evaluate_team(..., adverse_key="adverse")`` reads.

Each expert is deterministic and decentralized: a function of batched global observations that returns a
PettingZoo-style dict ``{agent: actions}`` in which each agent's action depends on its own local observation only
(the form ``JointDemos.record`` takes).

Tasks (``SUITE``):

==================  ==========  =======  ======  ===========================================================
task                kind        horizon  n_envs  interaction
==================  ==========  =======  ======  ===========================================================
door_two_stage      discrete    10       32      both press their switch (the one done first waits), then the
                                                 robot yields the doorway to the human
crossing_yield      discrete    20       32      the robot waits before a shared crossing cell while the human
                                                 is at or next to it
handover_wait       discrete    50       1       the robot fetches parts and hands them over; each side waits
                                                 for the other (hand busy / nothing offered)
point_reach         continuous  50       32      the human points at a target only it sees, the robot reaches
                                                 the pointed spot
crossing_flow       continuous  100      4       two lanes cross; the robot stops before the crossing while
                                                 the human passes
escort_rendezvous   continuous  200      8       the human walks to its goal; the robot meets it there and
                                                 keeps beside it without crowding it
==================  ==========  =======  ======  ===========================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

AGENTS = ("robot", "human")


class _TeamEnv(ParallelEnv):
    """Common machinery: spaces, seeding, horizon, per-agent dicts. Subclasses define the dynamics."""

    metadata = {"name": "team_env_v0", "render_modes": []}
    possible_agents = list(AGENTS)
    #: subclasses: local observation sizes, and the action space of each agent
    obs_dims: dict[str, int] = {}
    default_horizon = 10

    def __init__(self, horizon: int | None = None) -> None:
        self.horizon = int(horizon if horizon is not None else self.default_horizon)
        self.render_mode = None
        self.observation_spaces = {
            a: spaces.Box(0.0 if self._unit_obs else -1.0, 1.0, (self.obs_dims[a],), dtype=np.float32)
            for a in self.possible_agents
        }
        self.action_spaces = {a: self._action_space(a) for a in self.possible_agents}
        self.agents: list[str] = []
        self.np_random: np.random.Generator | None = None
        self.t = 0

    _unit_obs = True  # observations in [0, 1] (discrete tasks) or [-1, 1] (continuous ones)

    def _action_space(self, agent: str) -> spaces.Space:
        raise NotImplementedError

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # ---------------------------------------------------------------- PettingZoo API
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self.np_random is None:
            self.np_random, _ = seeding.np_random(seed)
        self.agents = list(self.possible_agents)
        self.t = 0
        self._reset_state()
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]):
        robot, human = actions["robot"], actions["human"]
        reward, adverse, terminated = self._transition(robot, human)
        self.t += 1
        truncated = self.t >= self.horizon and not terminated
        obs = self._observe()
        agents = list(self.agents)
        if terminated or truncated:
            self.agents = []
        return (
            obs,
            {a: float(reward) for a in agents},
            {a: bool(terminated) for a in agents},
            {a: bool(truncated) for a in agents},
            {a: {"adverse": int(adverse)} for a in agents},
        )

    def render(self) -> None:
        return None

    def close(self) -> None:
        pass

    # ---------------------------------------------------------------- dynamics (subclasses)
    def _reset_state(self) -> None:
        raise NotImplementedError

    def _observe(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        raise NotImplementedError


def _onehot(i: int, n: int) -> np.ndarray:
    out = np.zeros(n, dtype=np.float32)
    out[int(i)] = 1.0
    return out


# ==================================================================== discrete tasks
WAIT, PRESS, GO = 0, 1, 2


class DoorTwoStage(_TeamEnv):
    """Stage 1: each agent presses its own switch until its counter (1-3 presses, drawn at reset) reaches 0; the
    door opens when both are done (the one done first waits). Stage 2: the human goes through first, the robot
    waits until the doorway is clear and then goes. The episode ends when both are through.

    Actions (both): 0 wait, 1 press, 2 go through the door. Reward: +1 per agent through; -0.1 for a press with the
    counter at 0 or a go at a closed door; -2 for an adverse interaction.
    Adverse: the robot goes into the open doorway before the human is through (it cuts in; it is pushed back).
    Robot sees ``onehot(remaining presses, 4), door open, robot through, human through`` (7), the human
    ``onehot(remaining presses, 4), door open, human through`` (6). Expert return: 2.0 in every episode.
    """

    metadata = {"name": "door_two_stage_v0", "render_modes": []}
    obs_dims = {"robot": 7, "human": 6}
    default_horizon = 10

    def _action_space(self, agent: str) -> spaces.Space:
        return spaces.Discrete(3)

    def _reset_state(self) -> None:
        self.left = self.np_random.integers(1, 4, size=2)  # robot, human
        self.passed = np.zeros(2, dtype=bool)

    def _observe(self) -> dict[str, np.ndarray]:
        door = float(np.all(self.left == 0))
        robot = np.r_[_onehot(self.left[0], 4), door, float(self.passed[0]), float(self.passed[1])]
        human = np.r_[_onehot(self.left[1], 4), door, float(self.passed[1])]
        return {"robot": robot.astype(np.float32), "human": human.astype(np.float32)}

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        acts = (int(robot), int(human))
        door = bool(np.all(self.left == 0))
        human_was_through = bool(self.passed[1])
        reward, adverse = 0.0, 0
        for i, a in enumerate(acts):
            if a == PRESS:
                if self.left[i] > 0:
                    self.left[i] -= 1
                else:
                    reward -= 0.1
            elif a == GO and not self.passed[i]:
                if not door:
                    reward -= 0.1
                elif i == 0 and not human_was_through:
                    adverse += 1
                    reward -= 2.0
                else:
                    self.passed[i] = True
                    reward += 1.0
        return reward, adverse, bool(np.all(self.passed))


def door_two_stage_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot, human = obs[:, :7], obs[:, 7:]
    r_left, r_door, r_through, h_through_seen = robot[:, :4].argmax(1), robot[:, 4] > 0.5, robot[:, 5] > 0.5, robot[:, 6] > 0.5
    h_left, h_door, h_through = human[:, :4].argmax(1), human[:, 4] > 0.5, human[:, 5] > 0.5
    robot_act = np.where(r_left > 0, PRESS, np.where(r_door & h_through_seen & ~r_through, GO, WAIT))
    human_act = np.where(h_left > 0, PRESS, np.where(h_door & ~h_through, GO, WAIT))
    return {"robot": robot_act.astype(np.int64), "human": human_act.astype(np.int64)}


class CrossingYield(_TeamEnv):
    """Two loop lanes, the robot's of 6 cells and the human's of 5 (a step forward from the last cell returns to cell
    0), that share cell 3 (the crossing); with the lanes' different lengths the two meet there again and again.

    Actions (both): 0 wait, 1 step forward. Reward: +0.5 per agent that steps forward; -2 per collision.
    Adverse: both agents in the crossing after a step (a collision).
    Robot sees ``onehot(own cell, 6), crossing light`` (the human is at or next to the crossing), the human
    ``onehot(own cell, 6), robot in the crossing``. Expert: the human always steps; the robot steps unless it is
    next to the crossing and the light is on (it waits).
    """

    metadata = {"name": "crossing_yield_v0", "render_modes": []}
    obs_dims = {"robot": 7, "human": 7}
    default_horizon = 20
    lengths, crossing = (6, 5), 3

    def _action_space(self, agent: str) -> spaces.Space:
        return spaces.Discrete(2)

    def _reset_state(self) -> None:
        while True:
            self.pos = np.array([self.np_random.integers(0, n) for n in self.lengths])
            if not (self.pos[0] == self.crossing and self.pos[1] == self.crossing):
                break

    def _observe(self) -> dict[str, np.ndarray]:
        c = self.crossing
        light = float(self.pos[1] in (c - 1, c))
        robot = np.r_[_onehot(self.pos[0], 6), light]
        human = np.r_[_onehot(self.pos[1], 6), float(self.pos[0] == c)]
        return {"robot": robot.astype(np.float32), "human": human.astype(np.float32)}

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        moves = np.array([int(robot), int(human)])
        self.pos = (self.pos + moves) % np.array(self.lengths)
        collision = int(self.pos[0] == self.crossing and self.pos[1] == self.crossing)
        return 0.5 * float(moves.sum()) - 2.0 * collision, collision, False


def crossing_yield_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot = obs[:, :7]
    cell, light = robot[:, :6].argmax(1), robot[:, 6] > 0.5
    robot_act = np.where((cell == CrossingYield.crossing - 1) & light, 0, 1)
    return {"robot": robot_act.astype(np.int64), "human": np.ones(len(obs), dtype=np.int64)}


class HandoverWait(_TeamEnv):
    """The robot shuttles between a shelf (cell 0) and the handover station (cell 2); the human assembles.

    Robot actions: 0 wait, 1 move (toward the station when carrying a part, else toward the shelf; at the shelf
    without a part it picks one up), 2 give. Human actions: 0 wait, 1 take, 2 work on the part in hand (each work
    step finishes it with probability 0.35). A part changes hands when, at the station, the robot gives and the
    human takes with a free hand. Reward: +1 per finished part; -0.02 per non-wait action of either agent (effort);
    -1 per dropped part. Adverse: the robot gives while the human does not take, or has its hand full: the part
    drops. Robot sees ``onehot(cell, 3), carrying, human's hand free`` (5), the human ``part in hand, part
    offered at the station`` (2). Expert: the robot fetches, carries, and at the station gives when the human's hand
    is free, else waits; the human works while it holds a part, takes an offered part, else waits.
    """

    metadata = {"name": "handover_wait_v0", "render_modes": []}
    obs_dims = {"robot": 5, "human": 2}
    default_horizon = 50
    finish_prob = 0.35

    def _action_space(self, agent: str) -> spaces.Space:
        return spaces.Discrete(3)

    def _reset_state(self) -> None:
        self.cell = int(self.np_random.integers(0, 3))
        self.carrying = bool(self.np_random.integers(0, 2))
        self.has_part = bool(self.np_random.integers(0, 2))

    def _observe(self) -> dict[str, np.ndarray]:
        offered = float(self.cell == 2 and self.carrying)
        robot = np.r_[_onehot(self.cell, 3), float(self.carrying), float(not self.has_part)]
        human = np.array([float(self.has_part), offered])
        return {"robot": robot.astype(np.float32), "human": human.astype(np.float32)}

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        robot, human = int(robot), int(human)
        reward = -0.02 * (int(robot != 0) + int(human != 0))
        adverse = 0
        at_station = self.cell == 2 and self.carrying
        finished = self.has_part and human == 2 and self.np_random.random() < self.finish_prob
        if robot == 2 and at_station:
            if human == 1 and not self.has_part:
                self.carrying, self.has_part = False, True
            else:
                self.carrying = False
                adverse = 1
                reward -= 1.0
        elif robot == 1:
            if self.carrying:
                self.cell = min(self.cell + 1, 2)
            elif self.cell == 0:
                self.carrying = True
            else:
                self.cell -= 1
        if finished:
            self.has_part = False
            reward += 1.0
        return reward, adverse, False


def handover_wait_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot, human = obs[:, :5], obs[:, 5:]
    cell, carrying, free = robot[:, :3].argmax(1), robot[:, 3] > 0.5, robot[:, 4] > 0.5
    has_part, offered = human[:, 0] > 0.5, human[:, 1] > 0.5
    at_station = (cell == 2) & carrying
    robot_act = np.where(at_station, np.where(free, 2, 0), 1)
    human_act = np.where(has_part, 2, np.where(offered, 1, 0))
    return {"robot": robot_act.astype(np.int64), "human": human_act.astype(np.int64)}


# ==================================================================== continuous tasks
class _ContinuousTeamEnv(_TeamEnv):
    _unit_obs = False
    act_dims: dict[str, int] = {}

    def _action_space(self, agent: str) -> spaces.Space:
        return spaces.Box(-1.0, 1.0, (self.act_dims[agent],), dtype=np.float32)


class PointReach(_ContinuousTeamEnv):
    """The human sees a target in the square ``[-1, 1]^2`` and points (its action, a spot in the square); the robot
    sees its own position and the spot the human pointed at on the previous step (the centre at the start), and
    moves ``0.25 * action`` per step (2-D, clipped to the square).

    Reward: minus the robot's distance to the target after the step. Adverse: the robot's move runs into the
    workspace wall (its commanded position leaves the square by more than 0.01). Expert: the human points at the
    target; the robot moves straight to the pointed spot (as far as a step reaches).
    """

    metadata = {"name": "point_reach_v0", "render_modes": []}
    obs_dims = {"robot": 4, "human": 2}
    act_dims = {"robot": 2, "human": 2}
    default_horizon = 50
    step_size = 0.25

    def _reset_state(self) -> None:
        self.target = self.np_random.uniform(-0.9, 0.9, size=2)
        self.robot = self.np_random.uniform(-0.9, 0.9, size=2)
        self.pointer = np.zeros(2)

    def _observe(self) -> dict[str, np.ndarray]:
        return {"robot": np.r_[self.robot, self.pointer].astype(np.float32), "human": self.target.astype(np.float32)}

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        move = np.clip(np.asarray(robot, dtype=np.float64), -1.0, 1.0)
        wanted = self.robot + self.step_size * move
        adverse = int(np.any(np.abs(wanted) > 1.01))
        self.robot = np.clip(wanted, -1.0, 1.0)
        self.pointer = np.clip(np.asarray(human, dtype=np.float64), -1.0, 1.0)
        return -float(np.linalg.norm(self.robot - self.target)), adverse, False


def point_reach_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot, human = obs[:, :4], obs[:, 4:]
    move = np.clip((robot[:, 2:] - robot[:, :2]) / PointReach.step_size, -1.0, 1.0)
    return {"robot": move.astype(np.float32), "human": human.astype(np.float32)}


class CrossingFlow(_ContinuousTeamEnv):
    """Two loop lanes crossing at the origin: the human moves along x, the robot along y (positions in ``[-1, 1]``;
    past 1 an agent comes back at -1). Each agent's action sets its speed: it moves ``0.05 * max(action, 0)``.

    Reward: 10 x the distance both moved (0.5 per agent at full speed) and -2 per step in collision.
    Adverse: both within 0.15 of the origin after a step (a collision).
    Robot sees ``own y, human's x``, the human ``own x``. Expert: the human goes at full speed; the robot goes at
    full speed except in its waiting zone ``y in [-0.35, -0.15)`` while the human is at ``x in [-0.6, 0.2]``
    (approaching or in the crossing), where it stops (action -1).
    """

    metadata = {"name": "crossing_flow_v0", "render_modes": []}
    obs_dims = {"robot": 2, "human": 1}
    act_dims = {"robot": 1, "human": 1}
    default_horizon = 100
    speed, radius = 0.05, 0.15

    def _reset_state(self) -> None:
        self.robot_y = float(self.np_random.uniform(-1.0, -0.4))
        self.human_x = float(self.np_random.uniform(-1.0, 1.0))

    def _observe(self) -> dict[str, np.ndarray]:
        return {"robot": np.array([self.robot_y, self.human_x], dtype=np.float32),
                "human": np.array([self.human_x], dtype=np.float32)}

    @staticmethod
    def _wrap(x: float) -> float:
        return x - 2.0 if x > 1.0 else x

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        dr = self.speed * float(np.clip(np.asarray(robot, dtype=np.float64).reshape(-1)[0], 0.0, 1.0))
        dh = self.speed * float(np.clip(np.asarray(human, dtype=np.float64).reshape(-1)[0], 0.0, 1.0))
        self.robot_y, self.human_x = self._wrap(self.robot_y + dr), self._wrap(self.human_x + dh)
        collision = int(abs(self.robot_y) < self.radius and abs(self.human_x) < self.radius)
        return 10.0 * (dr + dh) - 2.0 * collision, collision, False


def crossing_flow_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot_y, human_x = obs[:, 0], obs[:, 1]
    stop = (robot_y >= -0.35) & (robot_y < -0.15) & (human_x >= -0.6) & (human_x <= 0.2)
    robot_act = np.where(stop, -1.0, 1.0)[:, None]
    return {"robot": robot_act.astype(np.float32), "human": np.ones((len(obs), 1), dtype=np.float32)}


class EscortRendezvous(_ContinuousTeamEnv):
    """The human walks to its goal (both drawn in ``[-0.6, 0.6]^2``; it moves ``0.05 * action`` per step); the robot,
    which sees its own position and the human's, meets it there and keeps at the human's side, 0.3 below it
    (it moves ``0.1 * action``). Positions are clipped to ``[-1, 1]^2``.

    Reward: minus the human's distance to its goal minus the robot's distance to its side spot (the human's position
    + (0, -0.3), clipped to the square). Adverse: the robot within 0.1 of the human (crowding it).
    Robot sees ``own x, y, human's x, y`` (4), the human ``own x, y, goal x, y`` (4). Expert: each moves straight to
    its spot as far as its step reaches.
    """

    metadata = {"name": "escort_rendezvous_v0", "render_modes": []}
    obs_dims = {"robot": 4, "human": 4}
    act_dims = {"robot": 2, "human": 2}
    default_horizon = 200
    human_step, robot_step, offset, crowd = 0.05, 0.1, np.array([0.0, -0.3]), 0.1

    def _reset_state(self) -> None:
        self.goal = self.np_random.uniform(-0.6, 0.6, size=2)
        self.human = self.np_random.uniform(-0.6, 0.6, size=2)
        self.robot = self.human + self.offset + self.np_random.uniform(-0.1, 0.1, size=2)

    def _observe(self) -> dict[str, np.ndarray]:
        return {"robot": np.r_[self.robot, self.human].astype(np.float32),
                "human": np.r_[self.human, self.goal].astype(np.float32)}

    def _side_spot(self) -> np.ndarray:
        return np.clip(self.human + self.offset, -1.0, 1.0)

    def _transition(self, robot: Any, human: Any) -> tuple[float, int, bool]:
        self.robot = np.clip(self.robot + self.robot_step * np.clip(np.asarray(robot, dtype=np.float64), -1, 1), -1, 1)
        self.human = np.clip(self.human + self.human_step * np.clip(np.asarray(human, dtype=np.float64), -1, 1), -1, 1)
        adverse = int(np.linalg.norm(self.robot - self.human) < self.crowd)
        reward = -float(np.linalg.norm(self.human - self.goal)) - float(np.linalg.norm(self.robot - self._side_spot()))
        return reward, adverse, False


def escort_rendezvous_expert(obs: np.ndarray) -> dict[str, np.ndarray]:
    robot, human = obs[:, :4], obs[:, 4:]
    spot = np.clip(robot[:, 2:] + EscortRendezvous.offset, -1.0, 1.0)
    robot_act = np.clip((spot - robot[:, :2]) / EscortRendezvous.robot_step, -1.0, 1.0)
    human_act = np.clip((human[:, 2:] - human[:, :2]) / EscortRendezvous.human_step, -1.0, 1.0)
    return {"robot": robot_act.astype(np.float32), "human": human_act.astype(np.float32)}


# ==================================================================== registry
@dataclass(frozen=True)
class Task:
    """One task of the suite."""

    name: str
    env_factory: Callable[..., ParallelEnv]
    expert: Callable[[np.ndarray], dict[str, np.ndarray]]
    horizon: int
    n_envs: int
    kind: str  # "discrete" or "continuous"
    #: the expert's lowest episode return over 100 seeded episodes (seeds 0-99), rounded down: the tests check it
    expert_min_return: float
    description: str

    def make_env(self) -> ParallelEnv:
        return self.env_factory(horizon=self.horizon)


SUITE: dict[str, Task] = {
    t.name: t
    for t in (
        Task("door_two_stage", DoorTwoStage, door_two_stage_expert, 10, 32, "discrete", 2.0,
             "press both switches (the first done waits), then the robot yields the doorway to the human"),
        Task("crossing_yield", CrossingYield, crossing_yield_expert, 20, 32, "discrete", 17.0,
             "the robot waits before a shared crossing cell while the human is at or next to it"),
        Task("handover_wait", HandoverWait, handover_wait_expert, 50, 1, "discrete", 4.0,
             "fetch-and-hand-over: the robot waits with the part for a free hand, the human waits for a part"),
        Task("point_reach", PointReach, point_reach_expert, 50, 32, "continuous", -10.0,
             "the human points at a target only it sees; the robot reaches the pointed spot"),
        Task("crossing_flow", CrossingFlow, crossing_flow_expert, 100, 4, "continuous", 90.0,
             "two lanes cross; the robot stops before the crossing while the human passes"),
        Task("escort_rendezvous", EscortRendezvous, escort_rendezvous_expert, 200, 8, "continuous", -30.0,
             "the human walks to its goal; the robot meets it there and keeps at its side without crowding it"),
    )
}


def rollout(env: ParallelEnv, policy: Callable[[np.ndarray], dict[str, np.ndarray]], seed: int | None = None
            ) -> tuple[float, int, int]:
    """One episode of a joint policy (batched global obs -> ``{agent: actions}``) on the raw parallel env.

    :return: (return, adverse interactions, steps)
    """
    obs, _ = env.reset(seed=seed)
    total, adverse, steps = 0.0, 0, 0
    while env.agents:
        global_obs = np.concatenate([obs["robot"], obs["human"]])[None]
        acts = policy(global_obs)
        actions = {a: (int(acts[a][0]) if isinstance(env.action_space(a), spaces.Discrete) else
                       np.asarray(acts[a][0], dtype=np.float32)) for a in env.agents}
        obs, rewards, _, _, infos = env.step(actions)
        total += rewards["robot"]
        adverse += infos["robot"]["adverse"]
        steps += 1
    return total, adverse, steps
