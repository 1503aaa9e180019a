"""Reward nets: g(s, a) on the raw global state and one-hot joint actions, shaping, running normalization."""

import pytest
import torch as th
from gymnasium import spaces

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_airl.reward_nets import RunningNorm, ShapedRewardNet, StateActionRewardNet, build_reward_net


@pytest.fixture
def discrete_layout() -> AgentLayout:
    return AgentLayout(["robot", "human"], [spaces.Box(0, 1, (3,)), spaces.Box(0, 1, (2,))], [spaces.Discrete(4), spaces.Discrete(2)])


@pytest.fixture
def box_layout() -> AgentLayout:
    return AgentLayout(["a", "b"], [spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (2,))], [spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (1,))])


def test_running_norm_matches_batch_statistics():
    norm = RunningNorm(3)
    data = th.randn(500, 3) * th.tensor([1.0, 5.0, 0.1]) + th.tensor([2.0, -1.0, 0.5])
    for chunk in data.split(64):
        norm.update_stats(chunk)
    assert th.allclose(norm.running_mean, data.mean(0), atol=1e-5)
    assert th.allclose(norm.running_var, data.var(0, unbiased=False), rtol=1e-4)
    out = norm(data)
    assert th.allclose(out.mean(0), th.zeros(3), atol=1e-4)
    assert th.allclose(out.std(0, unbiased=False), th.ones(3), atol=1e-3)


def test_discrete_actions_enter_one_hot_per_agent(discrete_layout):
    net = StateActionRewardNet(discrete_layout, hid_sizes=(8,), normalize_input=False)
    assert net.mlp[0].in_features == 5 + 4 + 2
    first = net.mlp[0]
    with th.no_grad():
        first.weight.zero_()
        first.bias.zero_()
        first.weight[0, 5 + 3] = 1.0  # robot action 3
        first.weight[1, 5 + 4 + 1] = 1.0  # human action 1
    seen = []
    net.mlp[1].register_forward_hook(lambda m, i, o: seen.append(o.detach().clone()))
    net(th.zeros(2, 5), th.tensor([[3, 1], [0, 0]]))
    assert seen[0][0, 0] == 1.0 and seen[0][0, 1] == 1.0
    assert seen[0][1, 0] == 0.0 and seen[0][1, 1] == 0.0


def test_bad_shapes_are_refused(discrete_layout):
    net = StateActionRewardNet(discrete_layout, hid_sizes=(8,))
    with pytest.raises(ValueError, match="obs"):
        net(th.zeros(2, 4), th.zeros(2, 2, dtype=th.long))
    with pytest.raises(ValueError, match="acts"):
        net(th.zeros(2, 5), th.zeros(2, 3, dtype=th.long))


def test_shaped_reward_formula(box_layout):
    net = build_reward_net(box_layout, hid_sizes=(16,), gamma=0.9)
    net.eval()
    obs, next_obs = th.randn(6, 4), th.randn(6, 4)
    acts = th.rand(6, 4) * 2 - 1
    dones = th.tensor([0, 1, 0, 0, 1, 0], dtype=th.float32)
    f = net(obs, acts, next_obs, dones)
    expected = net.base(obs, acts) + 0.9 * (1 - dones) * net.potential(next_obs) - net.potential(obs)
    assert th.allclose(f, expected)
    assert not th.allclose(net.potential(next_obs)[1], th.zeros(())), "the done mask, not h, must zero the term"


def test_training_updates_statistics_from_states_only(box_layout):
    net = build_reward_net(box_layout, hid_sizes=(8,))
    obs = th.full((10, 4), 3.0)
    next_obs = th.full((10, 4), -100.0)
    net.train()
    net(obs, th.zeros(10, 4), next_obs, th.zeros(10))
    assert th.allclose(net.potential.obs_norm.running_mean, th.full((4,), 3.0))
    assert th.allclose(net.base.obs_norm.running_mean, th.full((4,), 3.0))
    net.eval()
    before = net.base.obs_norm.running_mean.clone()
    net(next_obs, th.zeros(10, 4), next_obs, th.zeros(10))
    assert th.equal(before, net.base.obs_norm.running_mean)


def test_config_rebuilds_an_equal_net(box_layout):
    net = build_reward_net(box_layout, hid_sizes=(16, 8), potential_hid_sizes=(4,), activation="tanh", gamma=0.95)
    cfg = net.config()
    again = build_reward_net(box_layout, **{k: cfg[k] for k in ("hid_sizes", "potential_hid_sizes", "activation", "normalize_input", "gamma")})
    again.load_state_dict(net.state_dict())
    obs, acts = th.randn(3, 4), th.rand(3, 4)
    assert th.allclose(net(obs, acts, obs, th.zeros(3)), again(obs, acts, obs, th.zeros(3)))
    assert isinstance(again, ShapedRewardNet) and again.gamma == 0.95


def test_unknown_activation_and_gamma_are_refused(box_layout):
    with pytest.raises(ValueError, match="activation"):
        build_reward_net(box_layout, activation="swishy")
    with pytest.raises(ValueError, match="gamma"):
        build_reward_net(box_layout, gamma=1.5)
    assert build_reward_net(box_layout).gamma == 0.99  # the default discount of the shaping term
