"""DecActorCriticPolicy and LocalPolicy: decentralization, joint distribution, masking, deployment copies."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_ppo import DecActorCriticPolicy, LocalPolicy


def discrete_layout() -> AgentLayout:
    return AgentLayout(
        ["robot", "human"],
        [spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (5,))],
        [spaces.Discrete(3), spaces.Discrete(4)],
    )


def box_layout() -> AgentLayout:
    return AgentLayout(
        ["robot", "human"],
        [spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (5,))],
        [spaces.Box(-1, 1, (2,)), spaces.Box(-2, 2, (1,))],
    )


def equal_layout() -> AgentLayout:
    """Agents with equal local widths and action counts (as in onion sorting): the grouped-actor path."""
    return AgentLayout(
        ["robot", "human", "third"],
        [spaces.Box(-1, 1, (4,)), spaces.Box(-1, 1, (4,)), spaces.Box(-1, 1, (4,))],
        [spaces.Discrete(5), spaces.Discrete(5), spaces.Discrete(5)],
    )


def make_policy(agent_layout: AgentLayout, **kwargs) -> DecActorCriticPolicy:
    th.manual_seed(0)
    kwargs.setdefault("net_arch", dict(pi=[16, 16], vf=[16]))
    return DecActorCriticPolicy(agent_layout.observation_space, agent_layout.action_space, lambda _: 1e-3, agent_layout=agent_layout, **kwargs)


def dist_params(policy: DecActorCriticPolicy, obs: th.Tensor, agent: int) -> list[th.Tensor]:
    dist = policy.agent_distributions(obs)[agent]
    if policy.agent_layout.is_discrete:
        return [dist.distribution.logits]
    return [dist.distribution.mean, dist.distribution.stddev]


def random_obs(agent_layout: AgentLayout, n: int = 8) -> th.Tensor:
    return th.rand(n, agent_layout.global_obs_dim) * 2 - 1


POLICY_CASES = [
    (discrete_layout, {}),
    (box_layout, {}),
    (box_layout, {"use_sde": True}),
    (discrete_layout, {"share_parameters": True}),
    (equal_layout, {}),
    (equal_layout, {"group_actors": False}),
]


@pytest.mark.parametrize(("layout_fn", "kwargs"), POLICY_CASES)
def test_other_slices_do_not_change_an_agents_distribution(layout_fn, kwargs):
    agent_layout = layout_fn()
    policy = make_policy(agent_layout, **kwargs)
    if kwargs.get("use_sde"):
        policy.reset_noise(8)
    obs = random_obs(agent_layout)
    for i in range(agent_layout.n_agents):
        perturbed = obs.clone()
        for j in range(agent_layout.n_agents):
            if j != i:
                perturbed[:, agent_layout.obs_slices[j]] += th.randn_like(perturbed[:, agent_layout.obs_slices[j]]) * 3
        for a, b in zip(dist_params(policy, obs, i), dist_params(policy, perturbed, i)):
            assert th.equal(a, b)
        if kwargs.get("use_sde"):
            # the sampled actions (noise included) of agent i do not depend on the others' slices either
            s1 = agent_layout.split_actions(policy._predict(obs, deterministic=False))[i]
            s2 = agent_layout.split_actions(policy._predict(perturbed, deterministic=False))[i]
            assert th.allclose(s1, s2)


@pytest.mark.parametrize(("layout_fn", "kwargs"), POLICY_CASES)
def test_log_prob_gradient_wrt_other_slices_is_zero(layout_fn, kwargs):
    agent_layout = layout_fn()
    policy = make_policy(agent_layout, **kwargs)
    obs = random_obs(agent_layout).requires_grad_(True)
    actions, _, _ = policy.forward_per_agent(obs.detach())
    _, log_probs, _ = policy.evaluate_actions_per_agent(obs, actions)
    for i in range(agent_layout.n_agents):
        (grad,) = th.autograd.grad(log_probs[:, i].sum(), obs, retain_graph=True)
        own = th.zeros(agent_layout.global_obs_dim, dtype=th.bool)
        own[agent_layout.obs_slices[i]] = True
        assert th.count_nonzero(grad[:, ~own]) == 0
        assert th.count_nonzero(grad[:, own]) > 0


def test_global_actor_obs_sees_the_other_slices():
    """The same check fails for actors on the global state: the test can fail."""
    agent_layout = discrete_layout()
    policy = make_policy(agent_layout, actor_obs="global")
    obs = random_obs(agent_layout).requires_grad_(True)
    actions, _, _ = policy.forward_per_agent(obs.detach())
    _, log_probs, _ = policy.evaluate_actions_per_agent(obs, actions)
    (grad,) = th.autograd.grad(log_probs[:, 0].sum(), obs)
    assert th.count_nonzero(grad[:, agent_layout.obs_slices[1]]) > 0


@pytest.mark.parametrize(("layout_fn", "kwargs"), POLICY_CASES)
def test_joint_log_prob_and_entropy_are_sums(layout_fn, kwargs):
    agent_layout = layout_fn()
    policy = make_policy(agent_layout, **kwargs)
    obs = random_obs(agent_layout)
    actions, values, joint_log_prob = policy(obs)
    v, log_prob, entropy = policy.evaluate_actions(obs, actions)
    v2, log_probs, entropies = policy.evaluate_actions_per_agent(obs, actions)
    n = agent_layout.n_agents
    assert log_probs.shape == (8, n) and entropies.shape == (8, n) and v.shape == (8, 1)
    assert th.allclose(log_prob, log_probs.sum(1)) and th.allclose(entropy, entropies.sum(1))
    assert th.allclose(joint_log_prob, log_prob, atol=1e-5) and th.allclose(values, v)
    dists = policy.agent_distributions(obs)
    for i, (dist, a) in enumerate(zip(dists, policy._split_actions(actions))):
        assert th.allclose(dist.log_prob(a), log_probs[:, i])
    assert th.allclose(policy.predict_values(obs), v2)


def test_squashed_gsde_has_no_entropy():
    agent_layout = box_layout()
    policy = make_policy(agent_layout, use_sde=True, squash_output=True)
    obs = random_obs(agent_layout)
    actions, _, _ = policy(obs)
    assert actions.abs().max() <= 1
    _, log_prob, entropy = policy.evaluate_actions(obs, actions)
    assert entropy is None and th.isfinite(log_prob).all()
    acts, _ = policy.predict(obs.numpy(), deterministic=True)
    space = agent_layout.action_space
    assert np.all(acts >= space.low) and np.all(acts <= space.high)


def test_masked_actions_get_zero_probability():
    agent_layout = discrete_layout()
    policy = make_policy(agent_layout)
    obs = random_obs(agent_layout, 64)
    masks = np.ones((64, 7), dtype=bool)
    masks[:, 0] = False  # robot: action 0 invalid
    masks[:, 3:6] = False  # human: only action 3 valid
    dists = policy.agent_distributions(obs, masks)
    assert th.all(dists[0].distribution.probs[:, 0] == 0)
    assert th.allclose(dists[1].distribution.probs[:, 3], th.ones(64))
    actions, _, _ = policy(obs, action_masks=masks)
    assert th.all(actions[:, 0] != 0) and th.all(actions[:, 1] == 3)
    _, log_probs, entropies = policy.evaluate_actions_per_agent(obs, actions, masks)
    assert th.allclose(entropies[:, 1], th.zeros(64), atol=1e-6)
    assert th.allclose(log_probs[:, 1], th.zeros(64), atol=1e-6)
    det, _ = policy.predict(obs.numpy(), deterministic=True, action_masks=masks)
    assert det.dtype == np.int64 and det.shape == (64, 2)
    assert np.all(det[:, 0] != 0) and np.all(det[:, 1] == 3)
    single, _ = policy.predict(obs[0].numpy(), deterministic=True, action_masks=masks[0])
    assert single.shape == (2,)
    with pytest.raises(ValueError, match="action_masks"):
        policy.agent_distributions(obs, masks[:, :5])


@pytest.mark.parametrize(
    ("layout_fn", "kwargs"),
    [*POLICY_CASES, (box_layout, {"use_sde": True, "squash_output": True}), (discrete_layout, {"actor_obs": "global"})],
)
def test_local_policy_matches_joint_policy_and_round_trips(layout_fn, kwargs, tmp_path):
    agent_layout = layout_fn()
    policy = make_policy(agent_layout, **kwargs)
    obs = random_obs(agent_layout, 16).numpy()
    joint, _ = policy.predict(obs, deterministic=True)
    for i, agent in enumerate(agent_layout.agents):
        local = policy.local_policy(agent)
        local_obs = obs if kwargs.get("actor_obs") == "global" else agent_layout.local_obs(obs, agent)
        assert local.input_is_global == (kwargs.get("actor_obs") == "global")
        acts, state = local.predict(local_obs, deterministic=True)
        assert state is None
        np.testing.assert_allclose(acts, agent_layout.split_actions(joint)[i], rtol=1e-6, atol=1e-6)
        single, _ = local.predict(local_obs[0], deterministic=True)
        np.testing.assert_allclose(single, acts[0], atol=1e-6)
        path = tmp_path / f"{agent}.pt"
        local.save(str(path))
        loaded = LocalPolicy.load(str(path))
        np.testing.assert_array_equal(loaded.predict(local_obs, deterministic=True)[0], acts)
        assert loaded.agent == agent
        with pytest.raises(ValueError, match="last dimension"):
            local.predict(np.zeros((2, local.obs_dim + 1), dtype=np.float32))
        stochastic, _ = loaded.predict(local_obs, deterministic=False)
        assert stochastic.shape == acts.shape


def test_local_policy_masks():
    agent_layout = discrete_layout()
    local = make_policy(agent_layout).local_policy("human")
    mask = np.array([False, False, True, False])
    acts, _ = local.predict(np.zeros((5, 5), dtype=np.float32), action_mask=np.tile(mask, (5, 1)))
    assert np.all(acts == 2)
    assert local.predict(np.zeros(5, dtype=np.float32), action_mask=mask)[0] == 2


@pytest.mark.parametrize(("obs", "mask", "message"), [
    (np.zeros(5), np.ones(7, bool), r"action_mask must be bool \[4\].*got bool of shape \(7,\)"),
    (np.zeros((3, 5)), np.ones(4, bool), r"\[B, 4\] for B of them.*shape \(4,\)"),
    (np.zeros(5), np.array([np.nan, 1, 1, 1]), "other numbers or NaN"),
    (np.zeros((2, 5)), np.array([[True] * 4, [False] * 4]), "allows no action in row 1"),
    (np.zeros((2, 2, 5)), None, r"last dimension 5, \[5\] or \[B, 5\], got shape \(2, 2, 5\)"),
    (np.zeros(6), None, r"got shape \(6,\)"),
])
def test_local_policy_predict_refuses_what_it_cannot_act_on(obs, mask, message):
    local = make_policy(discrete_layout()).local_policy("human")
    with pytest.raises(ValueError, match=message):
        local.predict(obs.astype(np.float32), action_mask=mask)


def test_local_policy_predicts_nothing_for_an_empty_batch():
    discrete = make_policy(discrete_layout()).local_policy("human")
    assert discrete.predict(np.zeros((0, 5), np.float32))[0].shape == (0,)
    box = make_policy(box_layout()).local_policy("robot")
    empty = box.predict(np.zeros((0, box.obs_dim), np.float32))[0]
    assert empty.shape == (0, *box.action_space.shape) and empty.dtype == np.float32
    with pytest.raises(ValueError, match="for Discrete agents"):
        box.predict(np.zeros(box.obs_dim, np.float32), action_mask=np.ones(2, bool))


@pytest.mark.parametrize(
    ("layout_fn", "kwargs"),
    [(discrete_layout, {}), (equal_layout, {}), (box_layout, {}), (box_layout, {"use_sde": True, "squash_output": True})],
)
def test_onnx_export_matches_torch(layout_fn, kwargs, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    agent_layout = layout_fn()
    policy = make_policy(agent_layout, **kwargs)
    for agent in agent_layout.agents:
        local = policy.local_policy(agent)
        path = str(tmp_path / f"{agent}.onnx")
        local.export_onnx(path)
        session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        local_obs = np.random.default_rng(0).uniform(-1, 1, (7, local.obs_dim)).astype(np.float32)
        action, params = session.run(None, {"obs": local_obs})
        expected, _ = local.predict(local_obs, deterministic=True)
        np.testing.assert_allclose(action, expected, atol=1e-5)
        assert params.shape[0] == 7


def test_onnx_export_with_mask(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    local = make_policy(discrete_layout()).local_policy("robot")
    path = str(tmp_path / "robot.onnx")
    local.export_onnx(path, with_action_mask=True)
    session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    mask = np.zeros((4, 3), dtype=bool)
    mask[:, 1] = True
    action, _ = session.run(None, {"obs": np.zeros((4, 3), dtype=np.float32), "action_mask": mask})
    assert np.all(action == 1)


def test_share_parameters_groups_equal_agents():
    agent_layout = AgentLayout(
        ["a", "b", "c"],
        [spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,))],
        [spaces.Discrete(2), spaces.Discrete(2), spaces.Discrete(2)],
    )
    shared = make_policy(agent_layout, share_parameters=True)
    separate = make_policy(agent_layout)
    assert len(shared.mlp_extractor.actor_nets) == 2 and len(separate.mlp_extractor.actor_nets) == 3
    assert shared.mlp_extractor.actor_nets[0][0].in_features == 3 + 2  # local obs + one-hot id
    obs = th.zeros(1, agent_layout.global_obs_dim)
    logits = [d.distribution.logits for d in shared.agent_distributions(obs)]
    assert not th.allclose(logits[0], logits[1])  # same input, different ids


def test_constructor_parameters_rebuild_the_policy(tmp_path):
    agent_layout = box_layout()
    policy = make_policy(agent_layout, use_sde=True, actor_obs="global", share_parameters=True)
    path = str(tmp_path / "policy.zip")
    policy.save(path)
    loaded = DecActorCriticPolicy.load(path)
    assert loaded.agent_layout == agent_layout and loaded.actor_obs == "global" and loaded.share_parameters
    obs = random_obs(agent_layout).numpy()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], policy.predict(obs, deterministic=True)[0])


def test_bad_arguments_raise():
    agent_layout = discrete_layout()
    with pytest.raises(ValueError, match="agent_layout"):
        DecActorCriticPolicy(agent_layout.observation_space, agent_layout.action_space, lambda _: 1e-3)
    with pytest.raises(ValueError, match="actor_obs"):
        make_policy(agent_layout, actor_obs="joint")
    with pytest.raises(ValueError, match="observation space"):
        DecActorCriticPolicy(spaces.Box(-1, 1, (4,)), agent_layout.action_space, lambda _: 1e-3, agent_layout=agent_layout)
    with pytest.raises(ValueError, match="joint action space"):
        DecActorCriticPolicy(agent_layout.observation_space, spaces.MultiDiscrete([3, 3]), lambda _: 1e-3, agent_layout=agent_layout)
    with pytest.raises(ValueError, match="use_sde"):
        make_policy(agent_layout, use_sde=True)
    with pytest.raises(TypeError, match="net_arch"):
        make_policy(agent_layout, net_arch="big")
    with pytest.raises(ValueError, match="last dimension"):
        make_policy(agent_layout).predict_values(th.zeros(2, 5))
    with pytest.raises(NotImplementedError, match="agent_distributions"):
        make_policy(agent_layout).get_distribution(th.zeros(2, 8))


# ---------------------------------------------------------------------- grouped actors
def test_grouped_actors_only_when_possible():
    assert make_policy(equal_layout()).group_actors
    assert not make_policy(equal_layout(), share_parameters=True).group_actors
    assert not make_policy(equal_layout(), actor_obs="global").group_actors
    assert not make_policy(discrete_layout()).group_actors
    assert not make_policy(box_layout()).group_actors
    one = AgentLayout(["a"], [spaces.Box(-1, 1, (3,))], [spaces.Discrete(2)])
    assert not make_policy(one).group_actors  # a single agent keeps SB3's exact path
    with pytest.raises(ValueError, match="group_actors"):
        make_policy(discrete_layout(), group_actors=True)


def _masks(n: int, rng: np.random.Generator) -> np.ndarray:
    masks = rng.random((n, 15)) < 0.6
    for k in range(3):
        masks[:, 5 * k] = True  # at least one valid action per agent
    masks[: n // 2, 5:10] = True  # some rows fully valid for agent 1
    return masks


def test_grouped_actors_equal_the_per_agent_path():
    agent_layout = equal_layout()
    grouped, separate = make_policy(agent_layout), make_policy(agent_layout, group_actors=False)
    assert grouped.group_actors and not separate.group_actors
    # same initial weights (built per agent with the same RNG draws, then stacked), fewer parameter tensors
    assert sum(p.numel() for p in grouped.parameters()) == sum(p.numel() for p in separate.parameters())
    assert len(list(grouped.parameters())) < len(list(separate.parameters()))
    rng = np.random.default_rng(0)
    obs = random_obs(agent_layout, 32)
    for masks in (None, _masks(32, rng)):
        actions, _, _ = separate(obs, action_masks=masks)
        vg, lg, eg = grouped.evaluate_actions_per_agent(obs, actions, masks)
        vs, ls, es = separate.evaluate_actions_per_agent(obs, actions, masks)
        assert th.equal(vg, vs)
        assert th.allclose(lg, ls, atol=1e-5) and th.allclose(eg, es, atol=1e-5)
        for dg, ds in zip(grouped.agent_distributions(obs, masks), separate.agent_distributions(obs, masks)):
            assert th.allclose(dg.distribution.probs, ds.distribution.probs, atol=1e-6)
        np.testing.assert_array_equal(
            grouped.predict(obs.numpy(), deterministic=True, action_masks=masks)[0],
            separate.predict(obs.numpy(), deterministic=True, action_masks=masks)[0],
        )
        ga, gv, glp = grouped.forward_per_agent(obs, deterministic=True, action_masks=masks)
        sa, sv, slp = separate.forward_per_agent(obs, deterministic=True, action_masks=masks)
        assert th.equal(ga, sa) and th.equal(gv, sv) and th.allclose(glp, slp, atol=1e-5)


def test_grouped_actors_respect_masks():
    agent_layout = equal_layout()
    policy = make_policy(agent_layout)
    obs = random_obs(agent_layout, 256)
    masks = _masks(256, np.random.default_rng(1))
    actions, _, log_probs = policy.forward_per_agent(obs, action_masks=masks)
    chosen = masks.reshape(256, 3, 5)[np.arange(256)[:, None], np.arange(3)[None], actions.numpy()]
    assert chosen.all()
    _, lp, ent = policy.evaluate_actions_per_agent(obs, actions, masks)
    assert th.allclose(lp, log_probs) and th.isfinite(ent).all()
    only = np.zeros((256, 15), dtype=bool)
    only[:, [2, 5, 14]] = True  # one valid action each
    actions, _, log_probs = policy.forward_per_agent(obs, action_masks=only)
    assert th.all(actions == th.tensor([2, 0, 4]))
    assert th.allclose(log_probs, th.zeros_like(log_probs), atol=1e-6)
    _, _, ent = policy.evaluate_actions_per_agent(obs, actions, only)
    assert th.allclose(ent, th.zeros_like(ent), atol=1e-6)
    probs = th.stack([d.distribution.probs for d in policy.agent_distributions(obs, masks)], dim=1)
    assert th.all(probs[~th.as_tensor(masks).reshape(256, 3, 5)] == 0)


def test_grouped_policy_loads_per_agent_weights():
    agent_layout = equal_layout()
    separate = make_policy(agent_layout, group_actors=False)
    for p in separate.parameters():
        p.data.normal_()
    grouped = make_policy(agent_layout)
    grouped.load_state_dict(separate.state_dict())
    obs = random_obs(agent_layout, 16)
    np.testing.assert_array_equal(
        grouped.predict(obs.numpy(), deterministic=True)[0], separate.predict(obs.numpy(), deterministic=True)[0]
    )
    for agent in agent_layout.agents:
        a, b = grouped.local_policy(agent), separate.local_policy(agent)
        for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
            assert ka == kb and th.equal(va, vb)
