"""The small Dec-MDPs of ``benchmarks/small_dec_mdps.py`` (the defaults suite): PettingZoo's API test, the scripted
experts' returns, seeded resets, and a very short Dec-AIRL run on each (the full runs: ``benchmarks/defaults_suite.py``)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from gymnasium import spaces

from benchmarks import small_dec_mdps as mdps

TASKS = list(mdps.SUITE)


def test_suite_mix():
    kinds = [t.kind for t in mdps.SUITE.values()]
    assert len(mdps.SUITE) >= 6 and kinds.count("discrete") >= 3 and kinds.count("continuous") >= 2
    horizons = [t.horizon for t in mdps.SUITE.values()]
    assert min(horizons) == 10 and max(horizons) == 200
    assert {1, 32} <= {t.n_envs for t in mdps.SUITE.values()}
    for task in mdps.SUITE.values():
        env = task.make_env()
        assert env.possible_agents == ["robot", "human"]
        for agent in env.possible_agents:
            space = env.observation_space(agent)
            assert isinstance(space, spaces.Box) and space.dtype == np.float32
            assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
            expected = spaces.Discrete if task.kind == "discrete" else spaces.Box
            assert isinstance(env.action_space(agent), expected)


@pytest.mark.parametrize("name", TASKS)
def test_parallel_api(name):
    from pettingzoo.test import parallel_api_test

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(mdps.SUITE[name].make_env(), num_cycles=mdps.SUITE[name].horizon + 5)


@pytest.mark.parametrize("name", TASKS)
def test_expert_reaches_its_return(name):
    task = mdps.SUITE[name]
    env = task.make_env()
    for seed in range(5):
        ret, adverse, steps = mdps.rollout(env, task.expert, seed=seed)
        assert ret >= task.expert_min_return, (seed, ret)
        assert adverse == 0
        assert steps <= task.horizon
    if name == "door_two_stage":  # every episode: both through the door, no penalty
        assert ret == pytest.approx(2.0)
    # the expert is decentralized: each agent's action depends on its own local observation only
    obs = _visited_states(task)
    n_robot = env.observation_space("robot").shape[0]
    other = obs[np.random.default_rng(0).permutation(len(obs))]
    acts = task.expert(obs)
    robot_mixed = np.c_[obs[:, :n_robot], other[:, n_robot:]]
    human_mixed = np.c_[other[:, :n_robot], obs[:, n_robot:]]
    np.testing.assert_allclose(task.expert(robot_mixed)["robot"], acts["robot"])
    np.testing.assert_allclose(task.expert(human_mixed)["human"], acts["human"])


def _visited_states(task, n=200):
    env = task.make_env()
    rows = []
    seed = 0
    while len(rows) < n:
        obs, _ = env.reset(seed=seed)
        seed += 1
        while env.agents:
            g = np.concatenate([obs["robot"], obs["human"]])
            rows.append(g)
            acts = task.expert(g[None])
            obs, *_ = env.step({a: (acts[a][0] if task.kind == "continuous" else int(acts[a][0])) for a in env.agents})
    return np.asarray(rows[:n], dtype=np.float32)


@pytest.mark.parametrize("name", TASKS)
def test_seeded_resets_are_reproducible(name):
    task = mdps.SUITE[name]

    def trace(seed):
        env = task.make_env()
        rng = np.random.default_rng(123)
        obs, _ = env.reset(seed=seed)
        out = [np.concatenate([obs["robot"], obs["human"]])]
        for _ in range(2):  # two episodes: the second reset continues the seeded generator
            while env.agents:
                actions = {}
                for a in env.agents:
                    space = env.action_space(a)
                    actions[a] = int(rng.integers(space.n)) if task.kind == "discrete" else \
                        rng.uniform(space.low, space.high).astype(np.float32)
                obs, rewards, _, _, infos = env.step(actions)
                out.append(np.r_[obs["robot"], obs["human"], rewards["robot"], infos["robot"]["adverse"]])
            obs, _ = env.reset()
        return np.concatenate(out)

    np.testing.assert_array_equal(trace(7), trace(7))
    starts = {tuple(task.make_env().reset(seed=s)[0]["robot"]) + tuple(task.make_env().reset(seed=s)[0]["human"])
              for s in range(10)}
    assert len(starts) > 1


@pytest.mark.parametrize("name", TASKS)
def test_dec_airl_runs_briefly(name):
    from sb3_decairl import DecAIRL
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.evaluation import evaluate_team, lba

    task = mdps.SUITE[name]
    n_envs = min(task.n_envs, 8)
    demos = JointDemos.record(task.make_env(), task.expert, n_pairs=500, seed=0)
    assert len(demos) == 500
    env = task.make_env() if n_envs == 1 else make_joint_vec_env(
        task.env_factory, n_envs=n_envs, seed=1, env_kwargs={"horizon": task.horizon})
    trainer = DecAIRL(env, demos, seed=0, n_steps=1024 // n_envs, batch_size=256, demo_batch_size=256)
    trainer.learn(2048)
    assert trainer.gen_algo.num_timesteps >= 2048
    team = evaluate_team(make_joint_vec_env(task.env_factory, n_envs=2, seed=3, env_kwargs={"horizon": task.horizon}),
                         trainer, n_episodes=2, seed=3)
    assert np.isfinite(team["mean_reward"]) and team["mean_adverse"] >= 0
    if task.kind == "discrete":
        scores = lba(trainer, demos.obs[:100], expert_actions=demos.acts[:100])
        assert set(scores) == {"robot", "human"} and all(0.0 <= v <= 1.0 for v in scores.values())


def test_benchmark_report(tmp_path, monkeypatch):
    """``defaults_suite.py --report`` on made-up runs: the summary's median and worst seed, pass/fail, the plot."""
    from benchmarks import defaults_suite as suite
    monkeypatch.setattr(suite, "RESULTS", tmp_path)
    rows = []
    for name, task in mdps.SUITE.items():
        for seed in suite.SEEDS:
            row = {"task": name, "seed": seed, "kind": task.kind, "timesteps": suite.TIMESTEPS, "gen_kwargs": {},
                   "train_seconds": 10.0, "eval_seconds": 1.0, "learned": {"total_adverse": 0, "mean_adverse": 0.0,
                                                                         "mean_reward": 1.0},
                   "expert": {"mean_reward": 2.0, "mean_adverse": 0.0}}
            if task.kind == "discrete":
                row.update({"lba_robot": 1.0 - 0.1 * seed, "lba_human": 1.0, "lba_robot_on_waits": 1.0,
                            "lba_states": 100, "metric": 1.0 - 0.1 * seed, "passed": seed == 0})
            else:
                row.update({"random": {"mean_reward": 0.0}, "fraction": 0.5 + 0.25 * seed, "metric": 0.5 + 0.25 * seed,
                            "passed": seed == 2})
            rows.append(row)
    (tmp_path / "defaults_suite_runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    suite.main(["--report"])
    out = json.loads((tmp_path / "defaults_suite.json").read_text())
    door = out["tasks"]["door_two_stage"]
    assert door["lba_robot_median"] == pytest.approx(0.9) and door["lba_robot_worst"] == pytest.approx(0.8)
    assert door["worst_seed"] == 2 and door["passed"] is False and door["seeds_passed"] == 1
    reach = out["tasks"]["point_reach"]
    assert reach["fraction_median"] == pytest.approx(0.75) and reach["fraction_worst"] == pytest.approx(0.5)
    assert out["all_passed"] is False
    assert (tmp_path / "defaults_suite.png").stat().st_size > 10_000
