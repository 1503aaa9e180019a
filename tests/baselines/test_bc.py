"""BC: per-agent behaviour cloning on local observations, with the trainers' face."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_decairl.baselines import BC
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import onion_static_metrics


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(2000)


class CountEpochs(BaseCallback):
    def __init__(self, stop_after: int | None = None) -> None:
        super().__init__()
        self.epochs: list[int] = []
        self.stop_after = stop_after

    def _on_step(self) -> bool:
        self.epochs.append(self.locals["epoch"])
        return self.stop_after is None or len(self.epochs) < self.stop_after


def test_budget_is_demonstration_rows_in_whole_epochs(demos):
    callback = CountEpochs()
    model = BC(OnionSortingVecEnv(4, seed=0), demos, seed=0).learn(2 * len(demos) + 1, callback=callback)
    assert callback.epochs == [0, 1, 2]
    assert model.num_timesteps == 3 * len(demos)
    assert len(model.bc_losses) == 3 and model.bc_losses[-1] < model.bc_losses[0]
    stopped = CountEpochs(stop_after=2)
    BC(OnionSortingVecEnv(4, seed=0), demos, seed=0).learn(10 * len(demos), callback=stopped)
    assert stopped.epochs == [0, 1]


def test_fits_the_demonstrations_on_local_observations(demos):
    model = BC(OnionSortingVecEnv(4, seed=0), demos, seed=0).learn(10 * len(demos))
    assert model.gen_algo.policy.actor_obs == "local"
    metrics = onion_static_metrics(model, demos)
    assert metrics["lba_demo_robot"] > 0.95 and metrics["lba_demo_human"] > 0.95
    actions, _ = model.predict(demos.obs, deterministic=True, action_masks=model._expert_masks)
    assert model.agent_layout.actions_allowed(model._expert_masks, actions).all()
    # the robot's policy reads only its own slice: changing the human's slice leaves its action unchanged
    obs = demos.obs[:200].copy()
    before, _ = model.predict(obs, deterministic=True)
    shuffled = obs.copy()
    human = model.agent_layout.obs_slices[1]
    shuffled[:, human] = obs[np.random.default_rng(0).permutation(len(obs)), human]
    after, _ = model.predict(shuffled, deterministic=True)
    np.testing.assert_array_equal(after[:, 0], before[:, 0])
    assert (after[:, 1] != before[:, 1]).any()  # the human's own observation changed, and with it its actions


def test_seeded_save_load_and_no_reward(demos, tmp_path):
    a = BC(OnionSortingVecEnv(4, seed=0), demos, seed=3).learn(len(demos))
    b = BC(OnionSortingVecEnv(4, seed=0), demos, seed=3).learn(len(demos))
    for x, y in zip(a.gen_algo.policy.state_dict().values(), b.gen_algo.policy.state_dict().values()):
        assert th.equal(x, y)
    a.save(tmp_path / "bc.zip")
    loaded = BC.load(tmp_path / "bc.zip")
    assert type(loaded) is BC
    np.testing.assert_array_equal(loaded.predict(demos.obs[:30], deterministic=True)[0], a.predict(demos.obs[:30], deterministic=True)[0])
    assert not hasattr(a, "reward")  # behaviour cloning learns no reward
    with pytest.raises(ValueError, match="total_timesteps"):
        a.learn(0)


def test_bc_is_on_local_observations_only(demos):
    with pytest.raises(ValueError, match="own local observation"):
        BC(OnionSortingVecEnv(4, seed=0), demos, policy_kwargs={"actor_obs": "global"})


def test_bc_files_of_the_earlier_dec_airl_layout_still_load(demos, tmp_path):
    """BC wrote DecAIRL's file (``dec_airl.json`` naming the class BC) before it had a format of its own."""
    import json
    import zipfile

    from sb3_decairl import DecAIRL
    from sb3_decairl.algorithms import load_trainer

    earlier = DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, reward_hid_sizes=(), n_disc_updates_per_round=0)
    earlier.pretrain_bc(2)
    earlier.save(tmp_path / "plain.zip")
    with zipfile.ZipFile(tmp_path / "plain.zip") as src, zipfile.ZipFile(tmp_path / "old_bc.zip", "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "dec_airl.json":
                data = json.dumps({**json.loads(data), "algorithm": "BC"}).encode()
            dst.writestr(name, data)
    for loaded in (BC.load(tmp_path / "old_bc.zip"), load_trainer(tmp_path / "old_bc.zip")):
        assert type(loaded) is BC and loaded.bc_done
        np.testing.assert_array_equal(loaded.predict(demos.obs[:50], deterministic=True)[0],
                                      earlier.predict(demos.obs[:50], deterministic=True)[0])
    with pytest.raises(ValueError, match="holds a DecAIRL trainer, not a BC"):
        BC.load(tmp_path / "plain.zip")
    loaded.save(tmp_path / "new_bc")  # saved again, in BC's own format
    with zipfile.ZipFile(tmp_path / "new_bc.zip") as archive:
        assert "bc.json" in archive.namelist() and "dec_airl.json" not in archive.namelist()
    assert type(load_trainer(tmp_path / "new_bc.zip")) is BC
