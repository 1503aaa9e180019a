"""The -optimize samplers of dec_ppo and dec_airl: search spaces, gSDE only for Box actions, conversions."""

import pytest

optuna = pytest.importorskip("optuna")

from torch import nn  # noqa: E402

from sb3_decairl.zoo_samplers import (  # noqa: E402
    BOX_ACTION_SPACE,
    DEC_AIRL_SPACE,
    DEC_PPO_SPACE,
    FloatRange,
    convert_dec_airl_params,
    convert_dec_ppo_params,
    hidden_sizes,
    parse_search_space,
    reset_search_space,
    sample_dec_airl_params,
    sample_dec_ppo_params,
    search_space,
    set_search_space,
)


@pytest.fixture(autouse=True)
def _default_search_space():
    reset_search_space()
    yield
    reset_search_space()


def _trials(n: int, sampler, n_actions: int, n_envs: int = 2):
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.RandomSampler(seed=0))
    out = []
    for _ in range(n):
        trial = study.ask()
        out.append((trial, sampler(trial, n_actions, n_envs, {})))
        study.tell(trial, 0.0)
    return out


def test_discrete_actions_search_no_gsde():
    for trial, hp in _trials(10, sample_dec_ppo_params, n_actions=0):
        assert set(trial.params) == set(DEC_PPO_SPACE)
        assert "use_sde" not in hp and "log_std_init" not in hp["policy_kwargs"]
        assert hp["batch_size"] <= hp["n_steps"] * 2
        assert trial.user_attrs["batch_size_used"] == hp["batch_size"]
        assert hp["policy_kwargs"]["net_arch"]["pi"] == hidden_sizes(trial.params["net_arch"])
        assert hp["policy_kwargs"]["activation_fn"] in (nn.Tanh, nn.ReLU)
        assert not set(DEC_AIRL_SPACE) & set(hp)


def test_box_actions_search_gsde_and_sde_sample_freq_only_with_sde():
    trials = _trials(30, sample_dec_ppo_params, n_actions=11)
    seen_sde = set()
    for trial, hp in trials:
        assert {"use_sde", "log_std_init"} <= set(trial.params)
        assert -4.0 <= hp["policy_kwargs"]["log_std_init"] <= 1.0
        seen_sde.add(hp["use_sde"])
        assert ("sde_sample_freq" in hp) == hp["use_sde"] == ("sde_sample_freq" in trial.params)
    assert seen_sde == {False, True}


def test_dec_airl_searches_the_discriminator_too():
    for trial, hp in _trials(10, sample_dec_airl_params, n_actions=0, n_envs=4):
        assert set(DEC_AIRL_SPACE) <= set(trial.params)
        assert hp["gen_reward"] in ("airl", "softplus", "shaped")
        assert isinstance(hp["reward_hid_sizes"], tuple) and hp["reward_hid_sizes"] == tuple(hidden_sizes(trial.params["reward_hid_sizes"]))
        assert 1e-5 <= hp["disc_lr"] <= 1e-2
        assert hp["batch_size"] <= hp["n_steps"] * 4


def test_the_converter_rebuilds_what_the_sampler_gave():
    for trial, hp in _trials(5, sample_dec_airl_params, n_actions=11, n_envs=1000):
        assert convert_dec_airl_params(trial.params) == hp  # no clipping at n_envs=1000
    params = {"n_steps": 16, "batch_size": 1024, "net_arch": "64", "use_sde": False, "sde_sample_freq": 4}
    assert convert_dec_ppo_params(params, n_envs=2)["batch_size"] == 32
    assert "sde_sample_freq" not in convert_dec_ppo_params(params)


def test_the_search_space_can_be_narrowed_and_fixed():
    set_search_space(n_steps=[16, 32], learning_rate=(1e-4, 2e-4), gen_reward="softplus")
    space = search_space("dec_airl", box_actions=False)
    assert space["n_steps"] == [16, 32] and space["gen_reward"] == ["softplus"]
    assert space["learning_rate"] == FloatRange(1e-4, 2e-4, log=True)
    for trial, hp in _trials(5, sample_dec_airl_params, n_actions=0):
        assert hp["n_steps"] in (16, 32) and 1e-4 <= hp["learning_rate"] <= 2e-4 and hp["gen_reward"] == "softplus"
    reset_search_space()
    assert search_space("dec_ppo", box_actions=True) == {**DEC_PPO_SPACE, **BOX_ACTION_SPACE}


def test_command_line_entries_are_parsed_and_checked():
    parsed = parse_search_space(["n_steps:[16,32]", "learning_rate:(1e-4,1e-3)", "gen_reward:airl", "net_arch:['64x64']"])
    assert parsed == {"n_steps": [16, 32], "learning_rate": FloatRange(1e-4, 1e-3, log=True), "gen_reward": ["airl"],
                      "net_arch": ["64x64"]}
    bad = {
        "n_steps16": "name:value",
        "n_step:[16]": "unknown search-space parameter",
        "n_steps:(16,32)": "categorical",
        "n_steps:[]": "must not be empty",
        "n_steps:[16.5]": "integers",
        "use_sde:[1]": "True or False",
        "gen_reward:['gail']": "gen_reward choices",
        "net_arch:['64-64']": "hidden sizes",
        "activation_fn:['sigmoid']": "activation_fn choices",
        "learning_rate:(1e-3,1e-4)": "low <= high",
        "learning_rate:(0,1e-4)": "log-scale",
        "learning_rate:(1,2,3)": "(low, high)",
    }
    for item, message in bad.items():
        with pytest.raises(ValueError, match=message):
            parse_search_space([item])
    with pytest.raises(ValueError, match="algo must be"):
        search_space("ppo", box_actions=False)
