"""Onion sorting: the rules of docs/design.md, 5.1, the tabular model and expert, the batched VecEnv, perception."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from pettingzoo.test import parallel_api_test
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_decairl  # noqa: F401  (registers the gymnasium ids)
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.onion import model
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.envs.onion.env import (
    OnionSortingEnv,
    OnionSortingExpert,
    all_joint_combinations,
    make_joint_onion_sorting_env,
    perceive_global_state,
    reachable_joint_states,
    valid_joint_states,
    valid_local_states,
)

NOOP, DETECT, PICK, INSPECT, PLACE_CONV, PLACE_BIN = range(6)
UNK, BAD, GOOD = 0, 1, 2
O_UNK, O_CONV, O_FRONT, O_HOME = range(4)
E_BIN, E_CONV, E_FRONT, E_HOME = range(4)
#: a robot state that stays put under noop and never interacts with the human states used below
IDLE = (O_UNK, E_BIN, UNK)


@pytest.fixture(scope="module")
def expert() -> OnionSortingExpert:
    return OnionSortingExpert()


def decode(local_obs: np.ndarray) -> tuple[int, int, int, int]:
    """(onion, eef, prediction, interaction) of a one-hot local observation."""
    return (int(local_obs[0:4].argmax()), int(local_obs[4:8].argmax()), int(local_obs[8:11].argmax()), int(local_obs[11:13].argmax()))


def step_from(robot, human, actions, seed=0, **kwargs):
    """Reset with ``seed``, set the state, take one joint step."""
    env = OnionSortingEnv(**kwargs)
    env.reset(seed=seed)
    env.set_state(robot, human)
    return env, env.step({"robot": actions[0], "human": actions[1]})


def binomial_ok(successes: int, n: int, p: float, z: float = 4.5) -> bool:
    return abs(successes - n * p) <= z * np.sqrt(n * p * (1 - p)) + 1


# ---------------------------------------------------------------------------------- API checkers
@pytest.mark.parametrize("mode", ["reference", "batch"])
def test_pettingzoo_parallel_api(mode):
    parallel_api_test(OnionSortingEnv(mode=mode), num_cycles=300)


def test_gymnasium_checker():
    env = gym.make("sb3_decairl/OnionSorting-v0")
    assert isinstance(env.unwrapped, JointEnv)
    gym_check_env(env.unwrapped, skip_render_check=True)


def test_sb3_checker():
    sb3_check_env(make_joint_onion_sorting_env(), warn=True)


def test_spaces_and_layout():
    env = OnionSortingEnv()
    assert env.possible_agents == ["robot", "human"]
    for agent in env.possible_agents:
        assert env.observation_space(agent) == gym.spaces.Box(0, 1, (13,), np.float32)
        assert env.action_space(agent) == gym.spaces.Discrete(6)
    joint = make_joint_onion_sorting_env()
    assert joint.agent_layout.obs_dims == [13, 13]
    with pytest.raises(ValueError, match="agent"):
        env.observation_space("dog")


@pytest.mark.parametrize(
    "kwargs, match",
    [({"mode": "x"}, "mode"), ({"invalid_action": "x"}, "invalid_action"), ({"max_steps": 0}, "max_steps"),
     ({"n_onions": 0}, "n_onions"), ({"inspection_accuracy": 1.5}, "inspection_accuracy"), ({"render_mode": "human"}, "render_mode")],
)
def test_constructor_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OnionSortingEnv(**kwargs)


# ---------------------------------------------------------------------------------- states and start
def test_valid_local_combinations():
    valid = {(o, e, p) for o in range(4) for e in range(4) for p in range(3) if model.is_valid_combo(o, e, p)}
    assert len(valid) == 16 and valid_local_states().shape == (32, 13)
    assert not model.is_valid_combo(O_FRONT, E_HOME, BAD)  # onion in front, eef not in front
    assert not model.is_valid_combo(O_HOME, E_FRONT, BAD)  # onion at home, eef not at home
    assert not model.is_valid_combo(O_UNK, E_BIN, GOOD)  # onion unknown, prediction known
    assert not model.is_valid_combo(O_CONV, E_BIN, UNK)  # onion known, prediction unknown
    assert model.decode_local(model.encode_local(O_CONV, E_HOME, BAD, 1)) == (O_CONV, E_HOME, BAD, 1)
    with pytest.raises(ValueError):
        model.encode_local(O_FRONT, E_HOME, BAD, 0)


def test_start_distribution_uniform_and_eef_not_on_conveyor():
    env = OnionSortingEnv()
    counts = {}
    n = 2600
    for seed in range(n):
        obs, infos = env.reset(seed=seed)
        states = [decode(obs[a]) for a in env.possible_agents]
        for (o, e, p, flag) in states:
            assert e != E_CONV and model.is_valid_combo(o, e, p)
            assert flag == int(infos["robot"]["interaction"])
        key = states[0][:3]
        counts[key] = counts.get(key, 0) + 1
    assert len(counts) == 13
    assert all(binomial_ok(c, n, 1 / 13) for c in counts.values())


# ---------------------------------------------------------------------------------- valid actions
@pytest.mark.parametrize(
    "state, valid",
    [
        ((O_UNK, E_BIN, UNK), {NOOP, DETECT}),  # detect iff onion/prediction unknown
        ((O_CONV, E_HOME, BAD), {NOOP, PICK}),  # pick iff onion on conveyor and eef not on conveyor
        ((O_CONV, E_CONV, GOOD), {NOOP}),  # eef on conveyor: no pick
        ((O_HOME, E_HOME, GOOD), {NOOP, INSPECT, PLACE_CONV, PLACE_BIN}),  # onion in hand
        ((O_FRONT, E_FRONT, BAD), {NOOP, INSPECT, PLACE_CONV, PLACE_BIN}),
        ((O_UNK, E_CONV, UNK), {NOOP, DETECT}),
    ],
)
def test_valid_actions(state, valid):
    env = OnionSortingEnv()
    env.reset(seed=0)
    env.set_state(state, IDLE)
    mask = env.action_mask("robot")
    assert mask.dtype == np.int8 and mask.shape == (6,)  # PettingZoo / gymnasium sample(mask) convention
    assert env.action_space("robot").sample(mask) in np.flatnonzero(mask)
    assert set(np.flatnonzero(mask)) == valid
    joint = JointEnv(env)
    assert np.array_equal(joint.action_masks()[:6], mask)


# ---------------------------------------------------------------------------------- transitions
@pytest.mark.parametrize(
    "state, action, outcome",
    [
        ((O_CONV, E_BIN, GOOD), NOOP, (O_CONV, E_BIN, GOOD)),
        ((O_CONV, E_BIN, GOOD), PICK, (O_HOME, E_HOME, GOOD)),
        ((O_CONV, E_FRONT, BAD), PICK, (O_HOME, E_HOME, BAD)),
        ((O_HOME, E_HOME, GOOD), PLACE_CONV, (O_UNK, E_CONV, UNK)),
        ((O_FRONT, E_FRONT, BAD), PLACE_BIN, (O_UNK, E_BIN, UNK)),
    ],
)
def test_deterministic_transitions(state, action, outcome):
    _, (obs, *_rest) = step_from(state, IDLE, (action, NOOP))
    assert decode(obs["robot"])[:3] == outcome


@pytest.mark.parametrize(
    "state, action, p_first, first, second",
    [
        ((O_UNK, E_BIN, UNK), DETECT, 0.4, (O_CONV, E_HOME, BAD), (O_CONV, E_HOME, GOOD)),
        ((O_HOME, E_HOME, BAD), INSPECT, 0.9, (O_FRONT, E_FRONT, BAD), (O_FRONT, E_FRONT, GOOD)),
        ((O_HOME, E_HOME, GOOD), INSPECT, 0.3, (O_FRONT, E_FRONT, BAD), (O_FRONT, E_FRONT, GOOD)),
    ],
)
def test_stochastic_transitions(state, action, p_first, first, second):
    env = OnionSortingEnv()
    n, hits = 3000, 0
    for seed in range(n):
        env.reset(seed=seed)
        env.set_state((O_CONV, E_BIN, GOOD), state)  # the human acts; the robot idles on a non-interacting state
        obs, *_ = env.step({"robot": NOOP, "human": action})
        outcome = decode(obs["human"])[:3]
        assert outcome in (first, second)
        hits += outcome == first
    assert binomial_ok(hits, n, p_first)


# ---------------------------------------------------------------------------------- interaction flag
@pytest.mark.parametrize(
    "robot, human, flag",
    [
        ((O_FRONT, E_FRONT, GOOD), (O_FRONT, E_FRONT, GOOD), True),  # both about to place back
        ((O_UNK, E_BIN, UNK), (O_UNK, E_HOME, UNK), True),  # both about to detect
        ((O_CONV, E_BIN, BAD), (O_CONV, E_HOME, GOOD), True),  # both about to pick
        ((O_FRONT, E_FRONT, GOOD), (O_FRONT, E_FRONT, BAD), False),
        ((O_CONV, E_BIN, BAD), (O_HOME, E_HOME, GOOD), False),
        ((O_UNK, E_BIN, UNK), (O_CONV, E_HOME, GOOD), False),
    ],
)
def test_interaction_flag(robot, human, flag):
    env = OnionSortingEnv()
    env.reset(seed=0)
    obs = env.set_state(robot, human)
    assert decode(obs["robot"])[3] == decode(obs["human"])[3] == int(flag)
    assert env.interaction is flag


def test_interaction_flag_recomputed_after_step():
    # the human detects while the robot waits: both-unknown interaction becomes a non-interaction state
    env, (obs, _, _, _, infos) = step_from((O_UNK, E_BIN, UNK), (O_UNK, E_HOME, UNK), (NOOP, DETECT))
    assert decode(obs["robot"])[3] == decode(obs["human"])[3] == 0 and infos["human"]["interaction"] is False
    # the robot places its onion and the human places its own: both-unknown again, the flag turns on
    env, (obs, _, _, _, infos) = step_from((O_HOME, E_HOME, BAD), (O_FRONT, E_FRONT, GOOD), (PLACE_BIN, PLACE_CONV))
    assert decode(obs["robot"])[3] == decode(obs["human"])[3] == 1 and infos["robot"]["interaction"] is True


# ---------------------------------------------------------------------------------- rewards
@pytest.mark.parametrize(
    "robot, human, actions, reward",
    [
        ((O_HOME, E_HOME, BAD), IDLE, (PLACE_BIN, NOOP), 1.0),  # bad -> bin
        ((O_FRONT, E_FRONT, GOOD), IDLE, (PLACE_CONV, NOOP), 1.0),  # good -> conveyor
        ((O_HOME, E_HOME, GOOD), IDLE, (INSPECT, NOOP), 1.0),  # inspect a good onion at home
        ((O_HOME, E_HOME, BAD), IDLE, (INSPECT, NOOP), 0.0),
        ((O_FRONT, E_FRONT, GOOD), IDLE, (INSPECT, NOOP), 0.0),
        ((O_HOME, E_HOME, BAD), IDLE, (PLACE_CONV, NOOP), -1.0),  # bad -> conveyor
        ((O_HOME, E_HOME, GOOD), IDLE, (PLACE_BIN, NOOP), -1.0),  # good -> bin
        ((O_HOME, E_HOME, BAD), (O_FRONT, E_FRONT, GOOD), (PLACE_BIN, PLACE_CONV), 2.0),  # summed over agents
        ((O_UNK, E_BIN, UNK), (O_UNK, E_HOME, UNK), (DETECT, NOOP), -3.0),  # robot acts in interaction
        ((O_UNK, E_BIN, UNK), (O_UNK, E_HOME, UNK), (DETECT, DETECT), -3.0),
        ((O_UNK, E_BIN, UNK), (O_UNK, E_HOME, UNK), (NOOP, DETECT), 0.0),  # the human has right of way
        ((O_FRONT, E_FRONT, GOOD), (O_FRONT, E_FRONT, GOOD), (PLACE_CONV, PLACE_CONV), -1.0),  # +1 +1 -3
    ],
)
def test_reward_terms(robot, human, actions, reward):
    _, (_, rewards, terms, _, infos) = step_from(robot, human, actions)
    assert rewards == {"robot": reward, "human": reward}
    assert all(terms.values()) == (reward < 0)
    adverse = model.INTERACTION[model.COMBO_INDEX[robot], model.COMBO_INDEX[human]] and actions[0] and actions[1]
    assert infos["robot"]["adverse"] == bool(adverse)


# ---------------------------------------------------------------------------------- episode end
def test_truncation_after_max_steps():
    env = OnionSortingEnv(max_steps=5)
    env.reset(seed=1)
    for t in range(5):
        _, _, terms, truncs, _ = env.step({"robot": NOOP, "human": NOOP})
        assert not any(terms.values()) and all(truncs.values()) == (t == 4)
    assert env.agents == []
    with pytest.raises(ValueError, match="reset"):
        env.step({"robot": NOOP, "human": NOOP})


def test_negative_reward_terminates_unless_disabled():
    _, (_, _, terms, truncs, _) = step_from((O_HOME, E_HOME, GOOD), IDLE, (PLACE_BIN, NOOP))
    assert all(terms.values()) and not any(truncs.values())
    env, (_, rewards, terms, _, _) = step_from((O_HOME, E_HOME, GOOD), IDLE, (PLACE_BIN, NOOP), terminate_on_negative_reward=False)
    assert rewards["robot"] == -1.0 and not any(terms.values()) and env.agents


def test_invalid_action_sink_and_raise():
    env, (obs, rewards, terms, truncs, infos) = step_from(IDLE, IDLE, (PICK, NOOP))
    assert all(np.array_equal(obs[a], np.ones(13, np.float32)) for a in env.possible_agents)
    assert rewards == {"robot": 0.0, "human": 0.0} and all(terms.values()) and not any(truncs.values())
    assert infos["human"]["invalid"] and np.array_equal(env.state(), np.ones(26, np.float32))
    joint = JointEnv(OnionSortingEnv())
    joint.reset(seed=0)
    joint.parallel_env.set_state(IDLE, IDLE)
    obs, reward, terminated, truncated, _ = joint.step(np.array([0, PLACE_BIN]))
    assert np.array_equal(obs, np.ones(26, np.float32)) and reward == 0.0 and terminated and not truncated
    env = OnionSortingEnv(invalid_action="raise")
    env.reset(seed=0)
    env.set_state(IDLE, IDLE)
    with pytest.raises(ValueError, match="invalid actions"):
        env.step({"robot": PICK, "human": NOOP})
    with pytest.raises(ValueError, match="robot"):
        env.step({"robot": 7, "human": NOOP})


def test_seeded_runs_repeat():
    def run(seed):
        env = OnionSortingEnv()
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        trace = [env.state()]
        for _ in range(300):
            acts = {a: int(rng.choice(np.flatnonzero(env.action_mask(a)))) for a in env.possible_agents}
            _, rewards, terms, truncs, _ = env.step(acts)
            trace += [env.state(), rewards["robot"]]
            if all(terms.values()) or all(truncs.values()):
                env.reset()
        return np.concatenate([np.ravel(x) for x in trace])

    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


# ---------------------------------------------------------------------------------- batch mode
def test_batch_mode_counts(expert):
    env = OnionSortingEnv(mode="batch", n_onions=10)
    totals = {"tp": 0, "fp": 0, "tn": 0, "fn": 0}
    rng = np.random.default_rng(0)
    for seed in range(30):
        obs, infos = env.reset(seed=seed)
        assert infos["robot"]["onions_left"] == 10
        while env.agents:
            joint = np.concatenate([obs["robot"], obs["human"]])
            acts = expert.predict(joint)[0]
            obs, _, terms, truncs, infos = env.step({"robot": int(acts[0]), "human": int(acts[1])})
        info = infos["robot"]
        assert all(terms.values()) and info["onions_sorted"] == 10 == sum(info[k] for k in totals)
        assert info["fn"] == 0  # the expert only returns inspected onions, inspection is exact
        for k in totals:
            totals[k] += info[k]
    assert binomial_ok(totals["tp"] + totals["fn"], 300, 0.54)
    assert totals["fp"] > 0  # detected-bad good onions are binned without inspection
    # random valid play: counts stay consistent, and sorting mistakes show up as FN
    env = OnionSortingEnv(mode="batch", n_onions=5, terminate_on_negative_reward=False, inspection_accuracy=0.5)
    fn = 0
    for seed in range(20):
        env.reset(seed=seed)
        while env.agents:
            acts = {a: int(rng.choice(np.flatnonzero(env.action_mask(a)))) for a in env.possible_agents}
            _, _, _, _, infos = env.step(acts)
            info = infos["robot"]
            assert info["onions_sorted"] == sum(info[k] for k in totals) <= 5
        fn += info["fn"]
    assert fn > 0
    assert OnionSortingEnv(mode="batch", n_onions=7).max_steps == 140


def test_batch_mode_detect_marginal():
    env = OnionSortingEnv(mode="batch", n_onions=3)
    n, bad = 3000, 0
    for seed in range(n):
        env.reset(seed=seed)
        obs, *_ = env.step({"robot": DETECT, "human": NOOP})
        bad += decode(obs["robot"])[2] == BAD
    assert binomial_ok(bad, n, 0.4)


# ---------------------------------------------------------------------------------- tabular model, expert
def test_state_sets():
    combos = all_joint_combinations()
    assert combos.shape == (2304, 26) and len(np.unique(combos, axis=0)) == 2304
    assert valid_joint_states().shape == (256, 26)
    reach = reachable_joint_states()
    assert 0 < len(reach) <= 256
    idx = model.decode_global_obs(combos)
    assert (idx >= 0).sum() == 256
    valid_rows = combos[idx >= 0]
    assert np.array_equal(valid_rows, model.JOINT_OBS[idx[idx >= 0]])  # same interaction flags as the env
    p = model.transition_matrix()
    assert np.allclose(p.sum(-1), 1.0)


def test_expert_is_optimal(expert):
    values, q = model.value_iteration()
    exact = model.policy_value(expert.policy)
    assert np.allclose(exact, values, atol=1e-6)
    # no single-state deviation improves: Q^pi(s, a) <= V^pi(s)
    q_pi = model.JOINT_REWARD + model.DEFAULT_GAMMA * np.where(
        model.JOINT_CONTINUES, (model.JOINT_PROB * np.append(exact, 0.0)[model.JOINT_NEXT]).sum(-1), 0.0
    )
    assert np.all(q_pi <= exact[:, None] + 1e-6)
    assert np.allclose(expert.value(valid_joint_states()), exact)


def test_expert_waits_in_interaction_states(expert):
    inter = model.INTERACTION.reshape(-1)
    assert inter.any() and np.all(expert.robot_actions[inter] == NOOP)
    assert np.all(model.JOINT_VALID[np.arange(256), expert.policy])
    acts, state = expert.predict(valid_joint_states())
    assert acts.shape == (256, 2) and acts.dtype == np.int64 and state is None
    assert np.all(acts[inter, 0] == NOOP)


def test_expert_predict_shapes_and_outside_states(expert):
    single, _ = expert.predict(valid_joint_states()[3])
    assert single.shape == (2,)
    acts, _ = expert.predict(np.stack([np.ones(26, np.float32), np.zeros(26, np.float32)]))
    assert np.array_equal(acts, np.zeros((2, 2), np.int64))
    acts, _ = expert.predict(all_joint_combinations())
    assert acts.shape == (2304, 2)


def test_expert_mean_return_matches_rollouts(expert):
    venv = OnionSortingVecEnv(512, seed=0)
    obs = venv.reset()
    returns = []
    while len(returns) < 512:
        obs, _, dones, infos = venv.step(expert.predict(obs)[0])
        returns += [infos[i]["episode"]["r"] for i in np.flatnonzero(dones)]
        assert not venv.last_adverse.any() and not venv.last_invalid.any()
    returns = np.array(returns)
    assert abs(returns.mean() - expert.mean_return(100)) < 4 * returns.std() / np.sqrt(len(returns)) + 1e-6


# ---------------------------------------------------------------------------------- batched VecEnv
def random_valid_actions(masks: np.ndarray, rng: np.random.Generator, p_any: float = 0.0) -> np.ndarray:
    u = rng.random(masks.shape) * np.where(rng.random((len(masks), 1)) < p_any, True, masks)
    return np.stack([u[:, :6].argmax(1), u[:, 6:].argmax(1)], axis=1)


def test_vec_env_matches_dummy_vec_env_exactly():
    n = 6
    dummy = DummyVecEnv([lambda: Monitor(make_joint_onion_sorting_env(max_steps=30)) for _ in range(n)])
    venv = OnionSortingVecEnv(n, seed=42, max_steps=30)
    dummy.seed(42)
    assert np.array_equal(venv.reset(), dummy.reset())
    rng = np.random.default_rng(1)
    n_done = 0
    for _ in range(400):
        masks = venv.action_masks()
        assert np.array_equal(masks, get_action_masks(dummy))
        actions = random_valid_actions(masks, rng, p_any=0.05)
        o1, r1, d1, i1 = venv.step(actions)
        o2, r2, d2, i2 = dummy.step(actions)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert r1.dtype == np.float32 and o1.dtype == np.float32 and d1.dtype == bool
        for a, b in zip(i1, i2):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in b:
                n_done += 1
                assert np.array_equal(a["terminal_observation"], b["terminal_observation"])
                assert (a["episode"]["r"], a["episode"]["l"]) == (b["episode"]["r"], b["episode"]["l"])
    assert n_done > 50
    # a manual reset without seeds continues the streams in both
    assert np.array_equal(venv.reset(), dummy.reset())


def test_vec_env_auto_reset_semantics():
    venv = OnionSortingVecEnv(3, seed=0, max_steps=4)
    venv.reset()
    for t in range(4):
        obs, rewards, dones, infos = venv.step(np.zeros((3, 2), np.int64))
    assert dones.all() and all(info["TimeLimit.truncated"] for info in infos)
    assert all(info["episode"]["l"] == 4 for info in infos)
    # an invalid action: sink terminal observation, the returned obs is already the new episode's
    venv = OnionSortingVecEnv(2, seed=0)
    venv.reset()
    masks = venv.action_masks()
    bad = np.array([[int(np.flatnonzero(~masks[i, :6])[0]), 0] for i in range(2)])
    obs, rewards, dones, infos = venv.step(bad)
    assert dones.all() and np.all(rewards == 0) and venv.last_invalid.all()
    assert all(np.array_equal(info["terminal_observation"], np.ones(26, np.float32)) for info in infos)
    assert not any(info["TimeLimit.truncated"] for info in infos)
    assert np.all(model.decode_global_obs(obs) >= 0)


def test_vec_env_seeding_and_plumbing():
    a, b = OnionSortingVecEnv(4, seed=3), OnionSortingVecEnv(4, seed=3)
    assert np.array_equal(a.reset(), b.reset())
    a.seed(3)
    b.seed(4)
    assert not np.array_equal(a.reset(), b.reset())
    assert is_masking_supported(a) and get_action_masks(a).shape == (4, 12)
    assert a.get_attr("max_steps") == [100] * 4 and a.get_attr("agent_layout", indices=[1])[0].agents == ["robot", "human"]
    assert a.env_is_wrapped(Monitor) == [True] * 4
    with pytest.raises(AttributeError):
        a.get_attr("no_such_thing")
    with pytest.raises(AttributeError):
        a.env_method("no_such_method")
    with pytest.raises(ValueError, match="mode"):
        OnionSortingVecEnv(2, mode="batch")
    with pytest.raises(ValueError, match="actions"):
        a.step(np.zeros((3, 2), np.int64))
    rgb = OnionSortingVecEnv(2, seed=0, render_mode="rgb_array")
    rgb.reset()
    assert rgb.render().ndim == 3
    ansi = OnionSortingVecEnv(2, seed=0, render_mode="ansi")
    ansi.reset()
    assert all(isinstance(s, str) for s in ansi.env_method("render"))


# ---------------------------------------------------------------------------------- rendering, perception
def test_render_modes():
    env = OnionSortingEnv(render_mode="ansi")
    env.reset(seed=0)
    env.step({"robot": NOOP, "human": NOOP})
    text = env.render()
    assert isinstance(text, str) and "robot" in text and "\n" not in text
    env = OnionSortingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    env.set_state(IDLE, IDLE)
    env.step({"robot": PICK, "human": NOOP})
    assert env.render().shape == img.shape  # the sink picture


def test_perceive_global_state():
    states = np.repeat(valid_joint_states(), 40, axis=0)
    noisy = perceive_global_state(states, observer="robot", eps=0.3, rng=0)
    assert np.array_equal(noisy[:, :13], states[:, :13])  # the observer's own slice is untouched
    assert np.array_equal(noisy[:, 13:21], states[:, 13:21]) and np.array_equal(noisy[:, 24:], states[:, 24:])
    known = states[:, 21] == 0
    flipped = np.any(noisy[:, 21:24] != states[:, 21:24], axis=1)
    assert not flipped[~known].any()
    assert binomial_ok(int(flipped[known].sum()), int(known.sum()), 0.3)
    assert np.array_equal(perceive_global_state(states, "human", eps=0.0, rng=1), states)
    all_flipped = perceive_global_state(states, "human", eps=1.0, rng=1)
    robot_known = states[:, 8] == 0
    assert np.array_equal(all_flipped[robot_known][:, 9:11], states[robot_known][:, [10, 9]])
    assert np.array_equal(all_flipped[:, 13:], states[:, 13:])
    loc = perceive_global_state(states, "robot", eps=1.0, rng=2, also_onion_location=True)
    assert np.all(loc[:, 13:17].argmax(1) != states[:, 13:17].argmax(1))
    with pytest.raises(ValueError, match="observer"):
        perceive_global_state(states, observer="dog")
    with pytest.raises(ValueError, match="eps"):
        perceive_global_state(states, eps=2.0)
