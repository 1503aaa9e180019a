"""Scene of the cooperative feeding domain, built from stock pybullet and primitive shapes.

World frame: z up, the floor plane at ``z = 0``. The human sits at the origin facing ``+x``: a static
torso box (its base link, index ``-1``) with four revolute neck/head joints (links 0-3: neck pitch,
head pitch, head roll, head yaw; link 3 carries the head sphere) and fixed limb links 4-9 (upper arms,
forearms, thighs), so the link index of a contact names the body part. The robot is a KUKA iiwa
(``kuka_iiwa/model.urdf``, 7 revolute joints, end effector = link 6) on a pedestal in front of the
human, facing ``-x``. The spoon is a compound of six boxes (a 5 x 3.6 cm bowl with an 8 mm floor and a
12 mm rim, and a 15 cm handle) held by a fixed constraint on the end effector. Its body frame has
the origin at the centre of the bowl floor's top face, ``+z`` out of the bowl and ``+x`` from the
handle towards the bowl. Eight food spheres (r 5 mm, 1 g) lie in the bowl in a 2 x 2 x 2 grid.

Each scene lives in its own physics client; nothing here uses pybullet's default client.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as p
import pybullet_data

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

PHYSICS_DT = 0.02
GRAVITY = 9.81

ROBOT_BASE_POS: Vec3 = (0.95, 0.35, 0.45)
ROBOT_BASE_YAW = np.pi
ROBOT_EE_LINK = 6
ROBOT_REST_POSE = (0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0)

TORSO_POS: Vec3 = (0.0, 0.0, 0.75)
TORSO_HALF_EXTENTS: Vec3 = (0.1, 0.18, 0.25)
HEAD_RADIUS = 0.10
HEAD_MASS = 4.5
HEAD_LINK = 3
HUMAN_HEAD_JOINTS = (0, 1, 2, 3)
#: limits of neck pitch, head pitch, head roll, head yaw (degrees)
HUMAN_LIMITS_DEG = ((-10.0, 20.0), (-50.0, 50.0), (-34.0, 34.0), (-70.0, 70.0))
#: mouth target in the head link's centre-of-mass frame (about 1 cm outside the face)
MOUTH_OFFSET: Vec3 = (0.10, 0.0, -0.045)

SPOON_MASS = 0.05
SPOON_HANDLE_END = -0.179
#: where the spoon is held, in the end-effector link's centre-of-mass frame
SPOON_PARENT_FRAME_POS: Vec3 = (0.0, 0.0, 0.045)
SPOON_MAX_FORCE = 500.0

FOOD_RADIUS = 0.005
FOOD_MASS = 0.001
N_FOOD = 8
#: where removed (eaten, spilled) food is parked, far from everything (the plane's AABB reaches z = -10)
FOOD_PARKING: Vec3 = (5.0, 5.0, -20.0)
#: where the spoon is parked for one substep at reset (to drop every contact cache)
SPOON_PARKING: Vec3 = (-5.0, -5.0, -20.0)

@dataclass
class FeedingScene:
    """Body ids and fixed data of one built scene.

    :param client: pybullet physics client id
    :param robot: robot body id
    :param human: human body id
    :param spoon: spoon body id
    :param foods: food body ids
    :param robot_low: lower joint limits of the robot (rad)
    :param robot_high: upper joint limits of the robot (rad)
    :param human_low: lower limits of the human's head joints (rad)
    :param human_high: upper limits of the human's head joints (rad)
    :param ee_to_spoon: pose of the spoon in the end-effector URDF link frame (position, quaternion)
    :param spoon_constraint: id of the fixed constraint holding the spoon
    """

    client: int
    robot: int
    human: int
    spoon: int
    foods: list[int]
    robot_low: np.ndarray
    robot_high: np.ndarray
    human_low: np.ndarray
    human_high: np.ndarray
    ee_to_spoon: tuple[Vec3, Quat] = field(default=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
    spoon_constraint: int = -1


# ---------------------------------------------------------------------------------------------- build
def build_scene(client: int, num_solver_iterations: int = 10) -> FeedingScene:
    """Build the whole scene in ``client`` (world gravity 0: food gets its gravity from the env).

    :param client: a connected pybullet physics client id
    :param num_solver_iterations: constraint solver iterations (pybullet's default is 50)
    :return: the scene's body ids and limits
    """
    p.setGravity(0, 0, 0, physicsClientId=client)
    p.setTimeStep(PHYSICS_DT, physicsClientId=client)
    p.setPhysicsEngineParameter(
        numSolverIterations=num_solver_iterations, deterministicOverlappingPairs=1, physicsClientId=client
    )
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    p.loadURDF("plane.urdf", physicsClientId=client)
    robot = _build_robot(client)
    human = _build_human(client)
    spoon, constraint, ee_to_spoon = _build_spoon(client, robot)
    foods = [_build_food(client) for _ in range(N_FOOD)]
    low, high = _robot_limits(client, robot)
    human_limits = np.deg2rad(np.array(HUMAN_LIMITS_DEG))
    return FeedingScene(
        client=client,
        robot=robot,
        human=human,
        spoon=spoon,
        foods=foods,
        robot_low=low,
        robot_high=high,
        human_low=human_limits[:, 0].copy(),
        human_high=human_limits[:, 1].copy(),
        ee_to_spoon=ee_to_spoon,
        spoon_constraint=constraint,
    )


def _build_robot(client: int) -> int:
    base_orn = p.getQuaternionFromEuler((0.0, 0.0, ROBOT_BASE_YAW))
    robot = p.loadURDF(
        "kuka_iiwa/model.urdf", ROBOT_BASE_POS, base_orn, useFixedBase=True, physicsClientId=client
    )
    height = ROBOT_BASE_POS[2]
    shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=0.12, height=height, physicsClientId=client)
    visual = p.createVisualShape(
        p.GEOM_CYLINDER, radius=0.12, length=height, rgbaColor=(0.3, 0.3, 0.3, 1), physicsClientId=client
    )
    pedestal_pos = (ROBOT_BASE_POS[0], ROBOT_BASE_POS[1], height / 2)
    pedestal = p.createMultiBody(0, shape, visual, pedestal_pos, physicsClientId=client)
    for link in range(-1, p.getNumJoints(robot, physicsClientId=client)):
        p.setCollisionFilterPair(robot, pedestal, link, -1, 0, physicsClientId=client)
    return robot


def _robot_limits(client: int, robot: int) -> tuple[np.ndarray, np.ndarray]:
    infos = [p.getJointInfo(robot, j, physicsClientId=client) for j in range(7)]
    return np.array([i[8] for i in infos]), np.array([i[9] for i in infos])


def _capsule(client: int, radius: float, length: float, orn: Quat, rgba: tuple) -> tuple[int, int]:
    col = p.createCollisionShape(
        p.GEOM_CAPSULE, radius=radius, height=length, collisionFrameOrientation=orn, physicsClientId=client
    )
    vis = p.createVisualShape(
        p.GEOM_CAPSULE, radius=radius, length=length, visualFrameOrientation=orn, rgbaColor=rgba,
        physicsClientId=client,
    )
    return col, vis


def _build_human(client: int) -> int:
    skin = (0.9, 0.75, 0.65, 1.0)
    cloth = (0.2, 0.4, 0.7, 1.0)
    upright = (0.0, 0.0, 0.0, 1.0)
    along_x = p.getQuaternionFromEuler((0.0, np.pi / 2, 0.0))
    torso_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=TORSO_HALF_EXTENTS, physicsClientId=client)
    torso_vis = p.createVisualShape(
        p.GEOM_BOX, halfExtents=TORSO_HALF_EXTENTS, rgbaColor=cloth, physicsClientId=client
    )
    neck_col = p.createCollisionShape(
        p.GEOM_CAPSULE, radius=0.04, height=0.04, collisionFramePosition=(0, 0, 0.05), physicsClientId=client
    )
    neck_vis = p.createVisualShape(
        p.GEOM_CAPSULE, radius=0.04, length=0.04, visualFramePosition=(0, 0, 0.05), rgbaColor=skin,
        physicsClientId=client,
    )
    head_col = p.createCollisionShape(p.GEOM_SPHERE, radius=HEAD_RADIUS, physicsClientId=client)
    head_vis = p.createVisualShape(p.GEOM_SPHERE, radius=HEAD_RADIUS, rgbaColor=skin, physicsClientId=client)
    arm = _capsule(client, 0.045, 0.2, upright, cloth)
    forearm = _capsule(client, 0.04, 0.2, along_x, skin)
    thigh = _capsule(client, 0.07, 0.3, along_x, cloth)
    half_z = TORSO_HALF_EXTENTS[2]
    # (collision, visual, mass, position in parent frame, parent, joint type, axis, inertial offset)
    links = [
        (neck_col, neck_vis, 1.0, (0, 0, half_z), 0, p.JOINT_REVOLUTE, (0, 1, 0), (0, 0, 0)),
        (-1, -1, 0.1, (0, 0, 0.08), 1, p.JOINT_REVOLUTE, (0, 1, 0), (0, 0, 0)),
        (-1, -1, 0.1, (0, 0, 0), 2, p.JOINT_REVOLUTE, (1, 0, 0), (0, 0, 0)),
        (head_col, head_vis, HEAD_MASS, (0, 0, 0), 3, p.JOINT_REVOLUTE, (0, 0, 1), (0, 0, HEAD_RADIUS)),
        (*arm, 2.0, (0, 0.23, 0.12), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
        (*arm, 2.0, (0, -0.23, 0.12), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
        (*forearm, 1.5, (0.13, 0.23, -0.05), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
        (*forearm, 1.5, (0.13, -0.23, -0.05), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
        (*thigh, 8.0, (0.2, 0.09, -0.22), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
        (*thigh, 8.0, (0.2, -0.09, -0.22), 0, p.JOINT_FIXED, (0, 0, 1), (0, 0, 0)),
    ]
    human = p.createMultiBody(
        baseMass=0,
        baseCollisionShapeIndex=torso_col,
        baseVisualShapeIndex=torso_vis,
        basePosition=TORSO_POS,
        linkMasses=[link[2] for link in links],
        linkCollisionShapeIndices=[link[0] for link in links],
        linkVisualShapeIndices=[link[1] for link in links],
        linkPositions=[link[3] for link in links],
        linkOrientations=[upright] * len(links),
        linkInertialFramePositions=[link[7] for link in links],
        linkInertialFrameOrientations=[upright] * len(links),
        linkParentIndices=[link[4] for link in links],
        linkJointTypes=[link[5] for link in links],
        linkJointAxis=[link[6] for link in links],
        physicsClientId=client,
    )
    for link in (1, 2):  # shapeless links get no inertia from a shape; Featherstone needs some
        p.changeDynamics(human, link, localInertiaDiagonal=(1e-4, 1e-4, 1e-4), physicsClientId=client)
    for joint in HUMAN_HEAD_JOINTS:
        p.changeDynamics(human, joint, jointDamping=0.1, physicsClientId=client)
    return human


def _spoon_boxes() -> list[tuple[Vec3, Vec3]]:
    """(half extents, position) of the spoon's boxes in its body frame."""
    return [
        ((0.025, 0.018, 0.004), (0.0, 0.0, -0.004)),  # floor, 8 mm
        ((0.002, 0.022, 0.010), (0.027, 0.0, 0.002)),  # front rim, 12 mm above the floor
        ((0.002, 0.022, 0.010), (-0.027, 0.0, 0.002)),  # back rim
        ((0.025, 0.002, 0.010), (0.0, 0.020, 0.002)),  # left rim
        ((0.025, 0.002, 0.010), (0.0, -0.020, 0.002)),  # right rim
        ((0.075, 0.006, 0.003), (SPOON_HANDLE_END + 0.075, 0.0, -0.003)),  # handle, 15 cm
    ]


def _build_spoon(client: int, robot: int) -> tuple[int, int, tuple[Vec3, Quat]]:
    boxes = _spoon_boxes()
    n = len(boxes)
    col = p.createCollisionShapeArray(
        [p.GEOM_BOX] * n, halfExtents=[b[0] for b in boxes], collisionFramePositions=[b[1] for b in boxes],
        physicsClientId=client,
    )
    vis = p.createVisualShapeArray(
        [p.GEOM_BOX] * n, halfExtents=[b[0] for b in boxes], visualFramePositions=[b[1] for b in boxes],
        rgbaColors=[(0.8, 0.8, 0.85, 1.0)] * n, physicsClientId=client,
    )
    spoon = p.createMultiBody(SPOON_MASS, col, vis, (0, 0, 2), physicsClientId=client)
    # child frame: the end-effector's z axis runs along the handle (+x), its x axis out of the bowl (+z)
    child_orn = _quat_from_matrix(np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]))
    child_pos = (SPOON_HANDLE_END, 0.0, 0.0)
    constraint = p.createConstraint(
        robot, ROBOT_EE_LINK, spoon, -1, p.JOINT_FIXED, (0, 0, 0),
        parentFramePosition=SPOON_PARENT_FRAME_POS, childFramePosition=child_pos,
        childFrameOrientation=child_orn, physicsClientId=client,
    )
    p.changeConstraint(constraint, maxForce=SPOON_MAX_FORCE, physicsClientId=client)
    for link in (4, 5, 6):
        p.setCollisionFilterPair(robot, spoon, link, -1, 0, physicsClientId=client)
    com_offset = p.getDynamicsInfo(robot, ROBOT_EE_LINK, physicsClientId=client)[3]
    link_to_parent = p.multiplyTransforms(com_offset, (0, 0, 0, 1), SPOON_PARENT_FRAME_POS, (0, 0, 0, 1))
    inv_child = p.invertTransform(child_pos, child_orn)
    ee_to_spoon = p.multiplyTransforms(*link_to_parent, *inv_child)
    return spoon, constraint, ee_to_spoon


def _build_food(client: int) -> int:
    col = p.createCollisionShape(p.GEOM_SPHERE, radius=FOOD_RADIUS, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_SPHERE, radius=FOOD_RADIUS, rgbaColor=(0.9, 0.6, 0.1, 1), physicsClientId=client)
    return p.createMultiBody(FOOD_MASS, col, vis, FOOD_PARKING, physicsClientId=client)


def _quat_from_matrix(m: np.ndarray) -> Quat:
    """Quaternion (x, y, z, w) of a proper rotation matrix."""
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    return float(x), float(y), float(z), float(w)


# ---------------------------------------------------------------------------------------------- poses
def food_local_positions() -> np.ndarray:
    """Food centres in the spoon frame: a 2 x 2 x 2 grid resting on the bowl floor, shape ``(8, 3)``."""
    xs = (-0.007, 0.007)
    ys = (-0.006, 0.006)
    zs = (FOOD_RADIUS + 0.0005, 3 * FOOD_RADIUS + 0.001)
    return np.array([(x, y, z) for z in zs for x in xs for y in ys])


def spoon_pose(scene: FeedingScene) -> tuple[Vec3, Quat]:
    """The spoon's pose in the world (body frame: bowl floor centre)."""
    return p.getBasePositionAndOrientation(scene.spoon, physicsClientId=scene.client)


def spoon_pose_from_robot(scene: FeedingScene) -> tuple[Vec3, Quat]:
    """Where the constraint puts the spoon for the robot's current joint angles."""
    state = p.getLinkState(scene.robot, ROBOT_EE_LINK, computeForwardKinematics=True, physicsClientId=scene.client)
    return p.multiplyTransforms(state[4], state[5], *scene.ee_to_spoon)


def ee_target_for_spoon(scene: FeedingScene, pos: Vec3, orn: Quat) -> tuple[Vec3, Quat]:
    """End-effector URDF link pose that puts the spoon at ``(pos, orn)`` (the IK target)."""
    return p.multiplyTransforms(pos, orn, *p.invertTransform(*scene.ee_to_spoon))


def head_pose(scene: FeedingScene) -> tuple[Vec3, Quat]:
    """Head link centre-of-mass pose (head sphere centre)."""
    state = p.getLinkState(scene.human, HEAD_LINK, computeForwardKinematics=True, physicsClientId=scene.client)
    return state[0], state[1]


def mouth_position(scene: FeedingScene) -> np.ndarray:
    """Mouth target in the world."""
    pos, orn = head_pose(scene)
    return np.array(p.multiplyTransforms(pos, orn, MOUTH_OFFSET, (0, 0, 0, 1))[0])


def solve_spoon_ik(scene: FeedingScene, pos: Vec3, orn: Quat, max_iterations: int = 100) -> np.ndarray:
    """Robot joint angles that put the spoon at ``(pos, orn)``, starting from the robot's current angles.

    One ``calculateInverseKinematics`` call (iterating internally); the simulation state is not changed.
    """
    ee_pos, ee_orn = ee_target_for_spoon(scene, pos, orn)
    q = p.calculateInverseKinematics(
        scene.robot, ROBOT_EE_LINK, ee_pos, ee_orn, maxNumIterations=max_iterations, residualThreshold=1e-5,
        physicsClientId=scene.client,
    )
    return np.clip(np.array(q[:7]), scene.robot_low, scene.robot_high)
