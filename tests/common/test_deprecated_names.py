"""Renamed attributes and arguments: the earlier names still work, read-only, with a DeprecationWarning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sb3_decairl import DecAIRL
from sb3_decairl.common.joint_env import agent_layout_of
from sb3_decairl.dec_airl.reward_nets import build_reward_net
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.evaluation.callbacks import LBACallback
from sb3_decairl.evaluation.perceived_views import ActorsOnPerceivedStates

RENAMED = "layout is now called agent_layout"


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(300)


@pytest.fixture(scope="module")
def trainer(demos):
    return DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16)


def _alias_reads(obj) -> None:
    with pytest.warns(DeprecationWarning, match=f"{type(obj).__name__}.{RENAMED}"):
        assert obj.layout is obj.agent_layout
    with pytest.raises(AttributeError):
        obj.layout = obj.agent_layout  # read-only: the attribute is agent_layout


def test_trainers_demos_nets_and_callbacks_answer_to_layout_with_a_warning(trainer, demos):
    _alias_reads(trainer)
    _alias_reads(demos)
    _alias_reads(trainer.reward_net)
    _alias_reads(trainer.reward_net.base)
    _alias_reads(LBACallback(demos.obs[:10], demos.acts[:10], demos.agent_layout))
    _alias_reads(ActorsOnPerceivedStates(trainer, {}))


def test_the_package_reads_agent_layout_without_warnings(trainer, demos):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        assert agent_layout_of(trainer) is trainer.agent_layout
        assert build_reward_net(demos.agent_layout).agent_layout is demos.agent_layout
        assert trainer.agent_layout == demos.agent_layout


def test_actors_on_perceived_states_takes_layout_by_its_earlier_name(trainer):
    with pytest.warns(DeprecationWarning, match="ActorsOnPerceivedStates's layout is now called agent_layout"):
        team = ActorsOnPerceivedStates(trainer, {}, layout=trainer.agent_layout)
    assert team.agent_layout is trainer.agent_layout
    obs = np.zeros((2, trainer.agent_layout.global_obs_dim), dtype=np.float32)
    assert team.predict(obs, deterministic=True)[0].shape == (2, trainer.agent_layout.joint_action_dim)
    with pytest.raises(TypeError, match="give ActorsOnPerceivedStates agent_layout only"), pytest.warns(DeprecationWarning):
        ActorsOnPerceivedStates(trainer, {}, agent_layout=trainer.agent_layout, layout=trainer.agent_layout)


def test_the_earlier_imitation_module_still_gives_its_names_with_a_warning() -> None:
    import sb3_decairl.common.imitation_interop as earlier
    from sb3_decairl.interop import imitation

    with pytest.warns(DeprecationWarning, match="sb3_decairl.interop.imitation"):
        moved = earlier.joint_demos_from_imitation
    assert moved is imitation.joint_demos_from_imitation
    with pytest.raises(AttributeError):
        earlier.no_such_name  # noqa: B018 - the attribute access is the test
