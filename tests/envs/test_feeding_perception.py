"""The robot's perception model on the feeding env: a per-episode offset and per-step noise on what it perceives of
the human (robot observation entries 17-24), off by default; the unperturbed view stays in the robot's info."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")

from sb3_decairl.envs.feeding import ROBOT_PERCEIVED_HUMAN, FeedingEnv  # noqa: E402

HUMAN_HEAD = slice(14, 21)  # the human's own (true) head position and orientation
ROBOT_HEAD = slice(ROBOT_PERCEIVED_HUMAN.start, ROBOT_PERCEIVED_HUMAN.start + 7)


def _episode_errors(env: FeedingEnv, seed: int, steps: int = 4) -> np.ndarray:
    obs, infos = env.reset(seed=seed)
    errors = [obs["robot"][ROBOT_HEAD] - obs["human"][HUMAN_HEAD]]
    for _ in range(steps):
        obs, *_ = env.step({a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in env.agents})
        errors.append(obs["robot"][ROBOT_HEAD] - obs["human"][HUMAN_HEAD])
    return np.array(errors)


def test_off_by_default_the_robot_perceives_the_true_head():
    env = FeedingEnv()
    np.testing.assert_allclose(_episode_errors(env, seed=0), 0.0, atol=1e-6)
    _, infos = env.reset(seed=0)
    assert "true_observation" not in infos["robot"]


def test_the_episode_offset_holds_for_an_episode_and_changes_between_episodes():
    env = FeedingEnv(perception_episode_offset=0.1)
    first, second = _episode_errors(env, seed=0), _episode_errors(env, seed=1)
    np.testing.assert_allclose(first - first[0], 0.0, atol=1e-6)  # constant within the episode
    assert np.all(np.abs(first) <= 0.1 + 1e-6) and np.abs(first).max() > 0.01
    assert np.abs(first[0] - second[0]).max() > 1e-3
    np.testing.assert_allclose(_episode_errors(FeedingEnv(perception_episode_offset=0.1), seed=0), first)  # seeded


def test_per_step_noise_and_the_true_view_in_the_info():
    env = FeedingEnv(perception_noise=0.05)
    errors = _episode_errors(env, seed=0, steps=20)
    assert 0.02 < errors.std() < 0.08 and np.abs(errors.mean()) < 0.03
    obs, infos = env.reset(seed=3)
    true = infos["robot"]["true_observation"]
    np.testing.assert_allclose(true[ROBOT_HEAD], obs["human"][HUMAN_HEAD], atol=1e-6)
    outside = np.r_[0:ROBOT_PERCEIVED_HUMAN.start, ROBOT_PERCEIVED_HUMAN.stop:len(true)]
    np.testing.assert_array_equal(true[outside], obs["robot"][outside])  # only the perceived human is perturbed
    assert "true_observation" not in infos["human"]


@pytest.mark.parametrize("kwargs", [{"perception_noise": -0.1}, {"perception_episode_offset": float("nan")}])
def test_bad_sizes_are_refused(kwargs):
    with pytest.raises(ValueError, match="must be a finite number >= 0"):
        FeedingEnv(**kwargs)


def test_the_true_state_rule_recovers_the_state_behind_a_perturbed_observation():
    from sb3_decairl.common.joint_env import JointEnv
    from sb3_decairl.envs.feeding import feeding_true_state

    joint = JointEnv(FeedingEnv(perception_episode_offset=0.1, perception_noise=0.05, perception_offset=0.1))
    obs, info = joint.reset(seed=0)
    for _ in range(3):
        true_robot = joint.parallel_env._true_robot_observation
        np.testing.assert_allclose(feeding_true_state(obs)[:25], true_robot, atol=1e-6)
        assert np.abs(obs[:25] - true_robot).max() > 0.05
        obs, *_ = joint.step(np.zeros(joint.action_space.shape, dtype=np.float32))
    assert joint.true_state_rule is feeding_true_state and JointEnv(FeedingEnv()).true_state_rule is None


def test_the_perception_rule_perturbs_only_the_perceived_human_of_a_batch():
    from sb3_decairl.common.joint_env import JointEnv

    env = FeedingEnv(perception_episode_offset=0.1, perception_noise=0.01)
    joint = JointEnv(env)
    states = np.stack([joint.reset(seed=s)[0] for s in range(64)])
    from sb3_decairl.envs.feeding import feeding_true_state

    states = feeding_true_state(states)  # the true states, as demonstrations hold them
    perceived = joint.perception_rule(states, np.random.default_rng(0))
    delta = perceived - states
    assert np.abs(np.delete(delta, np.r_[ROBOT_PERCEIVED_HUMAN], axis=1)).max() == 0.0
    assert 0.04 < np.abs(delta[:, ROBOT_PERCEIVED_HUMAN]).mean() < 0.07  # uniform(-0.1, 0.1) plus a little noise
    np.testing.assert_array_equal(joint.perception_rule(states, np.random.default_rng(0)), perceived)  # seeded


def test_decairl_judges_true_states_and_warm_starts_on_perceived_ones():
    from sb3_decairl import DecAIRL
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import feeding_true_state
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    clean = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    demos = JointDemos.record(clean, FeedingScriptedExpert(clean.envs), n_pairs=64, seed=0)
    env = make_joint_vec_env(FeedingEnv, n_envs=1, seed=1, env_kwargs={"perception_episode_offset": 0.1})
    trainer = DecAIRL(env, demos, seed=0, n_steps=32, batch_size=32, demo_batch_size=32, bc_epochs=1, bc_batch_size=32)
    judged = []
    forward = trainer.reward_net.forward_parts

    def spy(obs, *args):
        judged.append(obs.cpu().numpy())
        return forward(obs, *args)

    trainer.reward_net.forward_parts = spy
    trainer.learn(32)
    assert judged and trainer.bc_done
    np.testing.assert_allclose(judged[-1], feeding_true_state(judged[-1]), atol=1e-6)  # no perception offset left


def test_actors_on_the_global_state_act_on_the_robots_view_at_deployment():
    """A global-state actor deployed beside a person: the robot's action comes from the state as the robot perceives it
    (the human's head and spoon force as the robot sees them), the human's from the true state."""
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import ROBOT_OBS_DIM, feeding_robot_view, feeding_true_state
    from sb3_decairl.evaluation.perceived_views import ActorsOnPerceivedStates, agent_view_rules

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=0, env_kwargs={"perception_offset": 0.1})
    obs = venv.reset()
    view = feeding_robot_view(obs)
    human_head = slice(ROBOT_OBS_DIM + HUMAN_HEAD.start, ROBOT_OBS_DIM + HUMAN_HEAD.stop)
    np.testing.assert_allclose(view[:, human_head], obs[:, ROBOT_HEAD])  # the robot's perceived head, not the true one
    assert np.abs(view[:, human_head] - obs[:, human_head]).max() > 0.05
    # the robot's view and the true state are inverses on the human's slice: the view holds the perceived head there,
    # and the true state of the view puts it back into the robot's perceived entries
    np.testing.assert_allclose(feeding_true_state(view)[:, ROBOT_HEAD], obs[:, ROBOT_HEAD])
    np.testing.assert_array_equal(view[:, :ROBOT_OBS_DIM], obs[:, :ROBOT_OBS_DIM])  # the robot's own slice unchanged
    rules = agent_view_rules(venv)
    assert set(rules) == {"robot"}
    assert agent_view_rules(make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)) == {}  # no perception model, no views

    class Reader:
        """A joint policy whose every action copies one entry of the human's head (so each agent's input shows)."""

        def predict(self, observation, state=None, episode_start=None, deterministic=False):
            head = np.asarray(observation)[:, ROBOT_OBS_DIM + HUMAN_HEAD.start : ROBOT_OBS_DIM + HUMAN_HEAD.start + 1]
            return np.repeat(head, venv.action_space.shape[0], axis=1), state

    team = ActorsOnPerceivedStates(Reader(), rules, agent_layout=venv.get_attr("agent_layout", [0])[0])
    acts, _ = team.predict(obs)
    robot_dims = team.agent_layout.action_dims[0]
    np.testing.assert_allclose(acts[:, :robot_dims], view[:, human_head.start : human_head.start + 1].repeat(robot_dims, 1))
    np.testing.assert_allclose(acts[:, robot_dims:], obs[:, human_head.start : human_head.start + 1].repeat(
        acts.shape[1] - robot_dims, 1))
    with pytest.raises(ValueError, match="not in the layout"):
        ActorsOnPerceivedStates(Reader(), {"nurse": feeding_robot_view}, agent_layout=team.agent_layout)
