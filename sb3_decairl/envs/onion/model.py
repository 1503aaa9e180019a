"""The tabular model of the onion-sorting Dec-MDP (docs/design.md, 5.1): states, rule tables, value iteration, expert.

Each agent's local state is ``(onion, eef, prediction, interaction)``:

- onion location: 0 unknown, 1 on conveyor, 2 in front (inspecting), 3 at home (hover)
- end-effector location: 0 in bin, 1 on conveyor, 2 in front, 3 at home
- prediction: 0 unknown, 1 bad (blemished), 2 good
- interaction: 0/1, a function of the joint state (same for both agents)

Of the 48 ``(onion, eef, prediction)`` combinations, 16 are valid ("combos", indexed 0..15 in
lexicographic order). A valid joint state is a pair of combos (256 of them, index ``16 * c_robot +
c_human``); its interaction flag follows from the rule. Index 256 is the absorbing sink reached by an
invalid joint action (all-ones observation, value 0). Joint actions are indexed ``6 * a_robot + a_human``.

All rule tables here are shared by :class:`~sb3_decairl.envs.onion.env.OnionSortingEnv`,
:class:`~sb3_decairl.envs.onion.vec_env.OnionSortingVecEnv` and the expert, so the three agree by
construction. Random draws come from a counter-based generator (:func:`counter_uniforms`) keyed by the
env's ``np_random``: a copy of the batched VecEnv seeded ``s`` draws exactly what the single env seeded
``s`` draws.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

AGENTS = ("robot", "human")
ONION_LOCATIONS = ("unknown", "conveyor", "front", "home")
EEF_LOCATIONS = ("bin", "conveyor", "front", "home")
PREDICTIONS = ("unknown", "bad", "good")
ACTIONS = ("noop", "detect", "pick", "inspect", "place_conveyor", "place_bin")
NOOP, DETECT, PICK, INSPECT, PLACE_CONVEYOR, PLACE_BIN = range(6)
UNKNOWN, BAD, GOOD = 0, 1, 2
O_UNKNOWN, O_CONVEYOR, O_FRONT, O_HOME = range(4)
E_BIN, E_CONVEYOR, E_FRONT, E_HOME = range(4)

N_ACTIONS = 6
N_JOINT_ACTIONS = N_ACTIONS * N_ACTIONS
LOCAL_OBS_DIM = 4 + 4 + 3 + 2
GLOBAL_OBS_DIM = 2 * LOCAL_OBS_DIM
#: offsets of the one-hot groups inside a local observation
ONION_SLICE, EEF_SLICE, PRED_SLICE, INTER_SLICE = slice(0, 4), slice(4, 8), slice(8, 11), slice(11, 13)

#: reference probabilities (docs/design.md, 5.1)
P_DETECT_BAD = 0.4
P_INSPECT_BAD_GIVEN_BAD = 0.9
P_INSPECT_BAD_GIVEN_GOOD = 0.3
INTERACTION_PENALTY = -3.0
#: batch-mode hidden-quality model: the reference marginals above follow from it (up to 2e-5)
P_BLEMISHED = 0.54
P_REPORT_BAD_GIVEN_BLEMISHED = 2.0 / 3.0
P_REPORT_BAD_GIVEN_GOOD = 0.087
#: default discount of value iteration
DEFAULT_GAMMA = 0.99


def is_valid_combo(onion: int, eef: int, pred: int) -> bool:
    """Whether ``(onion, eef, prediction)`` is a valid local combination (docs/design.md, 5.1)."""
    if onion == O_FRONT and eef != E_FRONT:
        return False
    if onion == O_HOME and eef != E_HOME:
        return False
    return (onion == O_UNKNOWN) == (pred == UNKNOWN)


COMBOS: np.ndarray = np.array(
    [(o, e, p) for o in range(4) for e in range(4) for p in range(3) if is_valid_combo(o, e, p)], dtype=np.int64
)
N_COMBOS = len(COMBOS)
N_JOINT_STATES = N_COMBOS * N_COMBOS
SINK = N_JOINT_STATES
COMBO_INDEX = np.full((4, 4, 3), -1, dtype=np.int64)
for _c, (_o, _e, _p) in enumerate(COMBOS):
    COMBO_INDEX[_o, _e, _p] = _c
#: combos allowed at the start of a reference episode (eef not on the conveyor)
START_COMBOS = np.flatnonzero(COMBOS[:, 1] != E_CONVEYOR)
#: combos allowed at the start of a batch episode (no onion in hand, eef not on the conveyor)
BATCH_START_COMBOS = np.flatnonzero((COMBOS[:, 1] != E_CONVEYOR) & (COMBOS[:, 0] == O_UNKNOWN))


def combo_of(onion: int, eef: int, pred: int) -> int:
    """The combo index of a valid ``(onion, eef, prediction)``; ``ValueError`` for an invalid one."""
    if not (0 <= onion < 4 and 0 <= eef < 4 and 0 <= pred < 3) or COMBO_INDEX[onion, eef, pred] < 0:
        raise ValueError(f"(onion, eef, prediction)={(onion, eef, pred)} is not a valid local combination")
    return int(COMBO_INDEX[onion, eef, pred])


def interaction_rule(onion_r: Any, pred_r: Any, onion_h: Any, pred_h: Any) -> Any:
    """The interaction flag of docs/design.md, 5.1 (works on scalars and arrays).

    True when both onions are in front with good predictions (both about to place back), both onions and
    predictions are unknown (both about to detect), or both onions are on the conveyor with known
    predictions (both about to pick).
    """
    both_place = (onion_r == O_FRONT) & (pred_r == GOOD) & (onion_h == O_FRONT) & (pred_h == GOOD)
    both_detect = (onion_r == O_UNKNOWN) & (pred_r == UNKNOWN) & (onion_h == O_UNKNOWN) & (pred_h == UNKNOWN)
    both_pick = (onion_r == O_CONVEYOR) & (pred_r != UNKNOWN) & (onion_h == O_CONVEYOR) & (pred_h != UNKNOWN)
    return both_place | both_detect | both_pick


# ---------------------------------------------------------------------------------- local rule tables
def _local_rules(onion: int, eef: int, pred: int, action: int) -> tuple[bool, float, tuple[int, int, int], tuple[int, int, int], float]:
    """(valid, p_first, first outcome, second outcome, reward term) of one local action."""
    known = onion != O_UNKNOWN and pred != UNKNOWN
    in_hand = known and onion == eef and eef != E_CONVEYOR
    stay = (onion, eef, pred)
    if action == NOOP:
        return True, 1.0, stay, stay, 0.0
    if action == DETECT:
        valid = onion == O_UNKNOWN or pred == UNKNOWN
        return valid, P_DETECT_BAD, (O_CONVEYOR, E_HOME, BAD), (O_CONVEYOR, E_HOME, GOOD), 0.0
    if action == PICK:
        valid = onion == O_CONVEYOR and eef != E_CONVEYOR
        return valid, 1.0, (O_HOME, E_HOME, pred), (O_HOME, E_HOME, pred), 0.0
    if action == INSPECT:
        p_bad = P_INSPECT_BAD_GIVEN_BAD if pred == BAD else P_INSPECT_BAD_GIVEN_GOOD
        reward = 1.0 if (onion == O_HOME and pred == GOOD) else 0.0
        return in_hand, p_bad, (O_FRONT, E_FRONT, BAD), (O_FRONT, E_FRONT, GOOD), reward
    if action == PLACE_CONVEYOR:
        reward = 1.0 if pred == GOOD else -1.0
        return in_hand, 1.0, (O_UNKNOWN, E_CONVEYOR, UNKNOWN), (O_UNKNOWN, E_CONVEYOR, UNKNOWN), reward
    reward = 1.0 if pred == BAD else -1.0
    return in_hand, 1.0, (O_UNKNOWN, E_BIN, UNKNOWN), (O_UNKNOWN, E_BIN, UNKNOWN), reward


def _build_local_tables() -> dict[str, np.ndarray]:
    valid = np.zeros((N_COMBOS, N_ACTIONS), dtype=bool)
    p_first = np.ones((N_COMBOS, N_ACTIONS))
    first = np.zeros((N_COMBOS, N_ACTIONS), dtype=np.int64)
    second = np.zeros((N_COMBOS, N_ACTIONS), dtype=np.int64)
    reward = np.zeros((N_COMBOS, N_ACTIONS))
    for c, (o, e, p) in enumerate(COMBOS):
        for a in range(N_ACTIONS):
            ok, pf, out1, out2, r = _local_rules(int(o), int(e), int(p), a)
            valid[c, a] = ok
            if ok:
                p_first[c, a], first[c, a], second[c, a], reward[c, a] = pf, COMBO_INDEX[out1], COMBO_INDEX[out2], r
            else:
                first[c, a] = second[c, a] = c
    return {"valid": valid, "p_first": p_first, "first": first, "second": second, "reward": reward}


LOCAL = _build_local_tables()
#: ``MASK_BY_CODE[onion, eef, prediction]``: valid local actions for every code, valid combination or not
MASK_BY_CODE: np.ndarray = np.array(
    [[[[_local_rules(o, e, p, a)[0] for a in range(N_ACTIONS)] for p in range(3)] for e in range(4)] for o in range(4)]
)
#: ``LOCAL_VALID[c, a]``: whether local action ``a`` is valid in combo ``c``
LOCAL_VALID: np.ndarray = LOCAL["valid"]
#: ``LOCAL_P_FIRST[c, a]``: probability of the first outcome (a uniform ``u < p`` picks it)
LOCAL_P_FIRST: np.ndarray = LOCAL["p_first"]
LOCAL_FIRST: np.ndarray = LOCAL["first"]
LOCAL_SECOND: np.ndarray = LOCAL["second"]
#: the agent's reward term (sorting and inspection terms; no interaction penalty)
LOCAL_REWARD: np.ndarray = LOCAL["reward"]

#: ``INTERACTION[c_robot, c_human]``
INTERACTION: np.ndarray = interaction_rule(
    COMBOS[:, None, 0], COMBOS[:, None, 2], COMBOS[None, :, 0], COMBOS[None, :, 2]
).astype(bool)


def joint_action_masks(obs: np.ndarray) -> np.ndarray:
    """Joint action masks ``bool [B, 12]`` from global observations ``[B, 26]`` (or one ``[26]``), by the rules.

    Each agent's valid actions follow from its own local state only, so a deployed robot can compute
    its mask from what it sees. Works for any (onion, eef, prediction) code, valid combination or not.
    """
    obs = np.asarray(obs, dtype=np.float32).reshape(-1, 2, LOCAL_OBS_DIM)
    onion, eef, pred = obs[..., 0:4].argmax(-1), obs[..., 4:8].argmax(-1), obs[..., 8:11].argmax(-1)
    return MASK_BY_CODE[onion, eef, pred].reshape(-1, 2 * N_ACTIONS)


def local_obs_vector(onion: int, eef: int, pred: int, interaction: int) -> np.ndarray:
    """The 13-feature one-hot local observation."""
    obs = np.zeros(LOCAL_OBS_DIM, dtype=np.float32)
    obs[onion] = obs[4 + eef] = obs[8 + pred] = obs[11 + int(interaction)] = 1.0
    return obs


#: ``LOCAL_OBS[c, i]``: one-hot local observation of combo ``c`` with interaction flag ``i``
LOCAL_OBS: np.ndarray = np.stack(
    [np.stack([local_obs_vector(*map(int, COMBOS[c]), i) for i in (0, 1)]) for c in range(N_COMBOS)]
)
#: the observation of the sink state (both agents see all ones)
SINK_LOCAL_OBS = np.ones(LOCAL_OBS_DIM, dtype=np.float32)
SINK_OBS = np.ones(GLOBAL_OBS_DIM, dtype=np.float32)
_CR, _CH = np.divmod(np.arange(N_JOINT_STATES), N_COMBOS)
#: ``JOINT_OBS[s]``: global observation of joint state ``s`` (row 256 is the sink)
JOINT_OBS: np.ndarray = np.concatenate(
    [
        np.concatenate([LOCAL_OBS[_CR, INTERACTION[_CR, _CH].astype(int)], LOCAL_OBS[_CH, INTERACTION[_CR, _CH].astype(int)]], axis=1),
        SINK_OBS[None],
    ]
).astype(np.float32)
#: ``JOINT_MASK[s]``: joint action mask (12 bools, robot then human); the sink allows only noops
JOINT_MASK: np.ndarray = np.concatenate(
    [np.concatenate([LOCAL_VALID[_CR], LOCAL_VALID[_CH]], axis=1), np.eye(2, N_ACTIONS, dtype=bool)[[0, 0]].reshape(1, -1)]
)


def _joint_reward() -> np.ndarray:
    ar, ah = np.divmod(np.arange(N_JOINT_ACTIONS), N_ACTIONS)
    reward = LOCAL_REWARD[_CR][:, ar] + LOCAL_REWARD[_CH][:, ah]
    reward = reward + INTERACTION_PENALTY * (INTERACTION[_CR, _CH][:, None] & (ar != NOOP)[None, :])
    valid = LOCAL_VALID[_CR][:, ar] & LOCAL_VALID[_CH][:, ah]
    return np.where(valid, reward, 0.0), valid


#: ``JOINT_REWARD[s, a]`` (0 for invalid joint actions) and ``JOINT_VALID[s, a]``
JOINT_REWARD, JOINT_VALID = _joint_reward()


# ---------------------------------------------------------------------------------- encodings
def encode_local(onion: int, eef: int, pred: int, interaction: int) -> int:
    """Index ``2 * combo + interaction`` (0..31) of a valid local state; ``ValueError`` otherwise."""
    if interaction not in (0, 1):
        raise ValueError(f"interaction must be 0 or 1, got {interaction}")
    return 2 * combo_of(onion, eef, pred) + int(interaction)


def decode_local(index: int) -> tuple[int, int, int, int]:
    """``(onion, eef, prediction, interaction)`` of a local state index from :func:`encode_local`."""
    if not 0 <= index < 2 * N_COMBOS:
        raise ValueError(f"local state index must be in [0, {2 * N_COMBOS}), got {index}")
    o, e, p = (int(v) for v in COMBOS[index // 2])
    return o, e, p, index % 2


def encode_joint(robot: tuple[int, int, int], human: tuple[int, int, int]) -> int:
    """Joint state index ``16 * c_robot + c_human`` of two ``(onion, eef, prediction)`` triples."""
    return N_COMBOS * combo_of(*robot) + combo_of(*human)


def decode_joint(index: int) -> tuple[tuple[int, int, int, int], tuple[int, int, int, int]]:
    """The two local states ``(onion, eef, prediction, interaction)`` of a joint state index."""
    if not 0 <= index < N_JOINT_STATES:
        raise ValueError(f"joint state index must be in [0, {N_JOINT_STATES}), got {index}")
    cr, ch = divmod(index, N_COMBOS)
    flag = int(INTERACTION[cr, ch])
    return (*map(int, COMBOS[cr]), flag), (*map(int, COMBOS[ch]), flag)  # type: ignore[return-value]


def decode_global_obs(obs: np.ndarray) -> np.ndarray:
    """Joint state indices of (a batch of) global observations; -1 where the observation is no valid state.

    The interaction features are ignored (the flag is a function of the rest), so an observation whose
    flag disagrees with the rule still decodes to its ``(onion, eef, prediction)`` pair.
    """
    obs = np.asarray(obs, dtype=np.float32)
    if obs.shape[-1:] != (GLOBAL_OBS_DIM,):
        raise ValueError(f"obs must have last dimension {GLOBAL_OBS_DIM}, got shape {obs.shape}")
    flat = obs.reshape(-1, 2, LOCAL_OBS_DIM)
    ok = np.all((flat == 0.0) | (flat == 1.0), axis=(1, 2))
    for group in (ONION_SLICE, EEF_SLICE, PRED_SLICE):
        ok &= np.all(flat[:, :, group].sum(-1) == 1.0, axis=1)
    o, e, p = (flat[:, :, g].argmax(-1) for g in (ONION_SLICE, EEF_SLICE, PRED_SLICE))
    combos = COMBO_INDEX[o, e, p]
    ok &= np.all(combos >= 0, axis=1)
    index = np.where(ok, combos[:, 0] * N_COMBOS + combos[:, 1], -1)
    return index.reshape(obs.shape[:-1])


# ---------------------------------------------------------------------------------- state sets
def valid_local_states() -> np.ndarray:
    """The 32 valid local observations ``[32, 13]``, in :func:`encode_local` order."""
    return LOCAL_OBS.reshape(2 * N_COMBOS, LOCAL_OBS_DIM).copy()


def valid_joint_states() -> np.ndarray:
    """The 256 valid joint states as global observations ``[256, 26]``, in joint-index order."""
    return JOINT_OBS[:N_JOINT_STATES].copy()


def all_joint_combinations() -> np.ndarray:
    """The paper's 48 x 48 = 2,304 global observations: every ``(onion, eef, prediction)`` per agent.

    Invalid combinations included; the interaction flag of both agents is computed by the rule.
    """
    triples = np.array([(o, e, p) for o in range(4) for e in range(4) for p in range(3)])
    r = np.repeat(triples, len(triples), axis=0)
    h = np.tile(triples, (len(triples), 1))
    flag = interaction_rule(r[:, 0], r[:, 2], h[:, 0], h[:, 2]).astype(int)
    eye4, eye3, eye2 = np.eye(4), np.eye(3), np.eye(2)
    parts = []
    for t in (r, h):
        parts += [eye4[t[:, 0]], eye4[t[:, 1]], eye3[t[:, 2]], eye2[flag]]
    return np.concatenate(parts, axis=1).astype(np.float32)


def start_distribution() -> np.ndarray:
    """Probability of each of the 256 joint states at the start of a reference episode."""
    dist = np.zeros((N_COMBOS, N_COMBOS))
    dist[np.ix_(START_COMBOS, START_COMBOS)] = 1.0 / len(START_COMBOS) ** 2
    return dist.reshape(-1)


# ---------------------------------------------------------------------------------- joint transitions
def _joint_outcomes() -> tuple[np.ndarray, np.ndarray]:
    """Next joint states ``[256, 36, 4]`` and their probabilities: the product of the two local outcomes."""
    ar, ah = np.divmod(np.arange(N_JOINT_ACTIONS), N_ACTIONS)
    pr = LOCAL_P_FIRST[_CR][:, ar]
    ph = LOCAL_P_FIRST[_CH][:, ah]
    nr = (LOCAL_FIRST[_CR][:, ar], LOCAL_SECOND[_CR][:, ar])
    nh = (LOCAL_FIRST[_CH][:, ah], LOCAL_SECOND[_CH][:, ah])
    nexts = np.stack([nr[i] * N_COMBOS + nh[j] for i in (0, 1) for j in (0, 1)], axis=-1)
    probs = np.stack([pr * ph, pr * (1 - ph), (1 - pr) * ph, (1 - pr) * (1 - ph)], axis=-1)
    nexts = np.where(JOINT_VALID[..., None], nexts, SINK)
    probs = np.where(JOINT_VALID[..., None], probs, np.array([1.0, 0.0, 0.0, 0.0]))
    return nexts, probs


JOINT_NEXT, JOINT_PROB = _joint_outcomes()
#: whether the episode goes on after ``(s, a)``: valid and non-negative reward (docs/design.md, 5.1 end rules)
JOINT_CONTINUES: np.ndarray = JOINT_VALID & (JOINT_REWARD >= 0)


def transition_matrix() -> np.ndarray:
    """Dense ``P[s, a, s']`` over the 256 joint states plus the sink (index 256), ``[257, 36, 257]``.

    The sink is absorbing. Episode ends on negative rewards are not part of ``P``; see
    :data:`JOINT_CONTINUES`.
    """
    p = np.zeros((N_JOINT_STATES + 1, N_JOINT_ACTIONS, N_JOINT_STATES + 1))
    s_idx = np.arange(N_JOINT_STATES)[:, None, None]
    a_idx = np.arange(N_JOINT_ACTIONS)[None, :, None]
    np.add.at(p, (np.broadcast_to(s_idx, JOINT_NEXT.shape), np.broadcast_to(a_idx, JOINT_NEXT.shape), JOINT_NEXT), JOINT_PROB)
    p[SINK, :, SINK] = 1.0
    return p


def _expected_next_value(values: np.ndarray) -> np.ndarray:
    """``sum_s' P[s, a, s'] V[s']`` for continuing ``(s, a)``, else 0; ``values`` over the 256 states."""
    padded = np.append(values, 0.0)
    return np.where(JOINT_CONTINUES, (JOINT_PROB * padded[JOINT_NEXT]).sum(-1), 0.0)


def value_iteration(gamma: float = DEFAULT_GAMMA, tol: float = 1e-12, max_iter: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
    """Optimal values ``V[256]`` and action values ``Q[256, 36]`` of the discounted joint model.

    Invalid joint actions lead to the sink (value 0); a negative reward ends the episode (no future).
    Value iteration, sped up by an exact evaluation of the greedy policy every 20 sweeps: it stops as
    soon as that policy is greedy with respect to its own exact value (the policy-iteration optimality
    test, so ``V`` is optimal to round-off), or when a sweep changes ``V`` by less than ``tol``. Results are cached and read-only.

    :param gamma: discount factor, in ``[0, 1)``
    :param tol: stop when the largest value change of a sweep is below it
    :param max_iter: sweep cap
    """
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1), got {gamma}")
    return _value_iteration(float(gamma), float(tol), int(max_iter))


@lru_cache(maxsize=8)
def _value_iteration(gamma: float, tol: float, max_iter: int) -> tuple[np.ndarray, np.ndarray]:
    values = np.zeros(N_JOINT_STATES)
    for sweep in range(1, max_iter + 1):
        q = JOINT_REWARD + gamma * _expected_next_value(values)
        new = q.max(axis=1)
        delta = np.abs(new - values).max()
        values = new
        if delta < tol:
            break
        if sweep % 20 == 0:
            policy = greedy_policy(q)
            values = policy_value(policy, gamma)
            if np.array_equal(greedy_policy(JOINT_REWARD + gamma * _expected_next_value(values)), policy):
                break
    q = JOINT_REWARD + gamma * _expected_next_value(values)
    values = q.max(axis=1)
    values.setflags(write=False)
    q.setflags(write=False)
    return values, q


def greedy_policy(q: np.ndarray, atol: float = 1e-9) -> np.ndarray:
    """Joint action index per state: among actions within ``atol`` of the best, the smallest index.

    Joint index ``6 * a_robot + a_human``, so ties go first to the robot's smallest action (noop: the
    robot waits whenever waiting is optimal, in interaction states and elsewhere), then to the human's.
    """
    best = q.max(axis=1, keepdims=True)
    return np.argmax(q >= best - atol, axis=1)


def policy_value(policy: np.ndarray, gamma: float = DEFAULT_GAMMA) -> np.ndarray:
    """Exact discounted value ``V^pi[256]`` of a deterministic joint policy (a linear solve)."""
    policy = np.asarray(policy, dtype=np.int64)
    s = np.arange(N_JOINT_STATES)
    p = np.zeros((N_JOINT_STATES, N_JOINT_STATES + 1))
    np.add.at(p, (np.broadcast_to(s[:, None], (N_JOINT_STATES, 4)), JOINT_NEXT[s, policy]), JOINT_PROB[s, policy])
    p = p[:, :N_JOINT_STATES] * JOINT_CONTINUES[s, policy][:, None]
    return np.linalg.solve(np.eye(N_JOINT_STATES) - gamma * p, JOINT_REWARD[s, policy])


def finite_horizon_return(policy: np.ndarray, horizon: int, gamma: float = 1.0) -> np.ndarray:
    """Exact expected return per start state of a deterministic joint policy over ``horizon`` steps.

    This is what an episode of the env with ``max_steps=horizon`` pays on average (undiscounted with
    ``gamma=1``).
    """
    if horizon < 0:
        raise ValueError(f"horizon must be non-negative, got {horizon}")
    policy = np.asarray(policy, dtype=np.int64)
    s = np.arange(N_JOINT_STATES)
    nexts, probs = JOINT_NEXT[s, policy], JOINT_PROB[s, policy] * JOINT_CONTINUES[s, policy][:, None]
    reward = JOINT_REWARD[s, policy]
    values = np.zeros(N_JOINT_STATES)
    for _ in range(horizon):
        values = reward + gamma * (probs * np.append(values, 0.0)[nexts]).sum(-1)
    return values


def _reachable(successors: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Joint indices reachable from the start states over ``(s, a)`` pairs allowed by ``mask[s, a]``."""
    seen = np.zeros(N_JOINT_STATES, dtype=bool)
    frontier = np.flatnonzero(start_distribution() > 0)
    seen[frontier] = True
    while frontier.size:
        nxt = successors[frontier][mask[frontier]].reshape(-1)
        nxt = np.unique(nxt[(nxt != SINK)])
        nxt = nxt[~seen[nxt]]
        seen[nxt] = True
        frontier = nxt
    return np.flatnonzero(seen)


def reachable_joint_state_indices(policy: np.ndarray | None = None) -> np.ndarray:
    """Joint indices reached at decision points from the start distribution.

    With ``policy=None``: under any valid joint actions whose episode goes on (steps ending the episode
    with a negative reward reach no further decision). With a policy: under that policy only.
    """
    succ = np.where(JOINT_PROB > 0, JOINT_NEXT, SINK)
    if policy is None:
        return _reachable(succ, JOINT_CONTINUES)
    mask = np.zeros_like(JOINT_CONTINUES)
    mask[np.arange(N_JOINT_STATES), np.asarray(policy)] = True
    return _reachable(succ, mask & JOINT_CONTINUES)


def reachable_joint_states() -> np.ndarray:
    """Global observations of the joint states reachable under any valid, continuing joint actions."""
    return JOINT_OBS[reachable_joint_state_indices()].copy()


# ---------------------------------------------------------------------------------- expert
class OnionSortingExpert:
    """The optimal joint policy of the onion-sorting Dec-MDP, from value iteration on the tabular model.

    Ties go to the smallest joint action index (see :func:`greedy_policy`): the robot waits in an
    interaction state whenever waiting is optimal, so the expert has no adverse interactions.
    Observations that are not a valid joint state (the all-ones sink, invalid combinations, broken
    one-hot codes) get the joint action ``(noop, noop)``, always valid. The interaction features of an
    observation are ignored (the flag follows from the rest).

    :param gamma: discount factor of value iteration (default 0.99)
    """

    def __init__(self, gamma: float = DEFAULT_GAMMA) -> None:
        self.gamma = float(gamma)
        self.values, self.q_values = value_iteration(self.gamma)
        self.policy = greedy_policy(self.q_values)
        self.robot_actions, self.human_actions = np.divmod(self.policy, N_ACTIONS)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3-style prediction: joint actions ``int64 [B, 2]`` for a batch ``[B, 26]``, ``[2]`` for one obs.

        The expert is deterministic; ``state``, ``episode_start`` and ``deterministic`` are ignored.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        index = decode_global_obs(obs.reshape(-1, GLOBAL_OBS_DIM))
        joint = np.where(index >= 0, self.policy[np.maximum(index, 0)], 0)
        actions = np.stack(np.divmod(joint, N_ACTIONS), axis=-1).astype(np.int64)
        return (actions[0] if single else actions), None

    def joint_action_index(self, state_index: np.ndarray | int) -> np.ndarray:
        """Joint action index ``6 * a_robot + a_human`` per joint state index."""
        return self.policy[np.asarray(state_index)]

    def value(self, observation: np.ndarray) -> np.ndarray:
        """The expert's exact discounted value of (a batch of) global observations (0 outside valid states)."""
        index = decode_global_obs(observation)
        exact = policy_value(self.policy, self.gamma)
        return np.where(index >= 0, exact[np.maximum(index, 0)], 0.0)

    def mean_return(self, max_steps: int = 100, gamma: float = 1.0) -> float:
        """Exact expected episode return from the reference start distribution, episodes of ``max_steps``."""
        return float(start_distribution() @ finite_horizon_return(self.policy, max_steps, gamma))

    def reachable_state_indices(self) -> np.ndarray:
        """Joint state indices the expert visits from the start distribution."""
        return reachable_joint_state_indices(self.policy)


# ---------------------------------------------------------------------------------- random stream
_M_EPISODE = np.uint64(0xD1B54A32D192ED03)
_M_COUNTER = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
#: draws per step: robot uses 0 and 1, human 2 and 3
DRAWS_PER_STEP = 4


def _mix(z: np.ndarray) -> np.ndarray:
    """splitmix64 finalizer on a uint64 array (in place)."""
    z ^= z >> _S30
    z *= _MIX1
    z ^= z >> _S27
    z *= _MIX2
    z ^= z >> _S31
    return z


def key_from_generator(generator: np.random.Generator) -> int:
    """A 64-bit stream key drawn from a gymnasium ``np_random`` generator."""
    return int(generator.integers(0, 2**63, dtype=np.int64))


def episode_streams(keys: np.ndarray, episodes: np.ndarray) -> np.ndarray:
    """Per-episode stream ids (uint64) from the env keys and episode counters."""
    z = np.asarray(keys, dtype=np.uint64) ^ (np.asarray(episodes, dtype=np.uint64) * _M_EPISODE)
    return _mix(z + _M_COUNTER)


def counter_uniforms(streams: np.ndarray, steps: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """Uniforms in ``[0, 1)``, ``[n, len(draws)]``: draw ``j`` of step ``t`` of stream ``k``.

    Step 0 holds the start-state draws; step ``t`` the draws of the ``t``-th step.
    """
    counters = np.asarray(steps, dtype=np.uint64)[:, None] * np.uint64(DRAWS_PER_STEP) + np.asarray(draws, dtype=np.uint64)[None, :]
    z = np.asarray(streams, dtype=np.uint64)[:, None] + (counters + np.uint64(1)) * _M_COUNTER
    return (_mix(z) >> _S11).astype(np.float64) * (1.0 / 9007199254740992.0)


def expert_for(venv: Any) -> OnionSortingExpert:
    """The onion domain's expert (``sb3_decairl.envs.domains``) for any ``VecEnv`` of the line: it reads the
    observations alone."""
    return OnionSortingExpert()
