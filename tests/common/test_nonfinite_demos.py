"""NaN and inf in demonstrations: the refusal names every bad field with its number of bad rows, and drop_nonfinite
returns the demonstrations without those rows (episodes split consistently) or without their episodes."""

from __future__ import annotations

import re

import numpy as np
import pytest
from gymnasium import spaces

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos

BOX = AgentLayout(["a", "b"], [spaces.Box(-10, 10, (2,)), spaces.Box(-10, 10, (1,))],
                  [spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (2,))])
DISCRETE = AgentLayout(["a", "b"], [spaces.Box(-10, 10, (2,)), spaces.Box(-10, 10, (1,))],
                       [spaces.Discrete(3), spaces.Discrete(2)])


def _arrays(layout: AgentLayout = BOX, bad_rows: dict[str, list[int]] | None = None) -> dict:
    """Three episodes of four rows; row ``i``'s obs are ``0.1 i + (0, 0.01, 0.02)``, its next_obs row ``i + 1``'s;
    episode 0 and 1 end terminal, episode 2 at a time limit; ``bad_rows`` puts NaN (inf for next_obs) there."""
    n = 12
    obs = (0.1 * np.arange(n + 1)[:, None] + np.array([0.0, 0.01, 0.02])).astype(np.float32)
    acts = (np.zeros((n, 3), dtype=np.float32) if not layout.is_discrete
            else np.stack([np.arange(n) % 3, np.arange(n) % 2], axis=1).astype(np.int64))
    arrays = dict(obs=obs[:-1].copy(), acts=acts, next_obs=obs[1:].copy(), dones=np.arange(n) % 4 == 3,
                  episode_index=np.arange(n) // 4, agent_layout=layout, rewards=np.arange(n, dtype=np.float32),
                  truncated=np.arange(n) == 11)
    if layout.is_discrete:
        arrays["action_masks"] = np.ones((n, 5), dtype=bool)
    for field, rows in (bad_rows or {}).items():
        value = np.inf if field == "next_obs" else np.nan
        arrays[field] = arrays[field].copy()
        if arrays[field].ndim == 2:
            arrays[field][rows, 0] = value
        else:
            arrays[field][rows] = value
    return arrays


def test_the_refusal_names_every_bad_field_with_its_bad_rows():
    arrays = _arrays(bad_rows={"obs": [1, 5], "acts": [5], "rewards": [9, 10]})
    arrays["obs"][1, 1] = np.nan  # two bad values in one row: still one bad row
    with pytest.raises(ValueError) as caught:
        JointDemos(**arrays)
    message = str(caught.value)
    assert "obs contains NaN or inf in 2 rows (first row 1)" in message
    assert "acts contains NaN or inf in 1 row (first row 5)" in message
    assert "rewards contains NaN or inf in 2 rows (first row 9)" in message
    assert "next_obs" not in message
    assert "4 of 12 rows hold NaN or inf" in message and "drop_nonfinite" in message


def test_the_refusal_after_a_change_names_each_field_too():
    demos = JointDemos(**_arrays())
    demos.next_obs[3, 0] = np.inf
    demos.rewards[[0, 1, 2]] = np.nan
    with pytest.raises(ValueError, match=re.escape("next_obs contains NaN or inf in 1 row (first row 3); rewards "
                                                   "contains NaN or inf in 3 rows (first row 0): 4 of 12")):
        demos.validate()


def test_drop_by_episode_keeps_the_other_episodes_as_they_are():
    demos = JointDemos(**_arrays(bad_rows={"obs": [1], "next_obs": [2]}), validate=False)
    np.testing.assert_array_equal(demos.nonfinite_rows(), np.isin(np.arange(12), [1, 2]))
    clean = demos.drop_nonfinite(by="episode")
    np.testing.assert_array_equal(clean.episode_index, [1] * 4 + [2] * 4)
    np.testing.assert_array_equal(clean.obs, demos.obs[4:])
    np.testing.assert_array_equal(clean.dones, demos.dones[4:])
    np.testing.assert_array_equal(clean.truncated, demos.truncated[4:])


def test_drop_by_row_splits_the_episodes_it_cuts():
    demos = JointDemos(**_arrays(bad_rows={"obs": [1], "acts": [7], "rewards": [8]}), validate=False)
    clean = demos.drop_nonfinite(by="row")
    kept = [0, 2, 3, 4, 5, 6, 9, 10, 11]
    np.testing.assert_array_equal(clean.obs, demos.obs[kept])
    np.testing.assert_array_equal(clean.next_obs, demos.next_obs[kept])
    np.testing.assert_array_equal(clean.rewards, demos.rewards[kept])
    # episode 0 split at row 1, episode 1 lost its last row, episode 2 its first
    np.testing.assert_array_equal(clean.episode_index, [0, 1, 1, 2, 2, 2, 3, 3, 3])
    np.testing.assert_array_equal(clean.dones, [True, False, True, False, False, True, False, False, True])
    np.testing.assert_array_equal(clean.truncated, [True, False, False, False, False, True, False, False, True])
    np.testing.assert_array_equal(clean.terminals, [False, False, True, False, False, False, False, False, False])
    trajectories = clean.to_trajectories()  # each episode a run of consecutive steps
    assert [len(t) for t in trajectories] == [1, 2, 3, 3]


def test_drop_keeps_the_masks_of_discrete_demonstrations():
    arrays = _arrays(DISCRETE, bad_rows={"obs": [4]})
    arrays["action_masks"][:, 2] = np.arange(12) != 6  # agent a may not play 2 in row 6 (it plays 0 there)
    demos = JointDemos(**arrays, validate=False)
    with pytest.raises(ValueError, match=r"obs contains NaN or inf in 1 row \(first row 4\)"):
        demos.validate()
    for by, kept in (("row", np.arange(12) != 4), ("episode", np.arange(12) // 4 != 1)):
        clean = demos.drop_nonfinite(by=by)
        np.testing.assert_array_equal(clean.action_masks, arrays["action_masks"][kept])
        np.testing.assert_array_equal(clean.acts, arrays["acts"][kept])


def test_drop_without_bad_rows_and_refusals():
    demos = JointDemos(**_arrays())
    assert demos.drop_nonfinite(by="row") == demos and demos.drop_nonfinite(by="episode") == demos
    assert not demos.nonfinite_rows().any()
    with pytest.raises(ValueError, match="by must be 'row' or 'episode'"):
        demos.drop_nonfinite(by="rows")
    everywhere = JointDemos(**_arrays(bad_rows={"obs": [0, 4, 8]}), validate=False)
    with pytest.raises(ValueError, match="every episode holds a row with NaN or inf"):
        everywhere.drop_nonfinite(by="episode")
    assert len(everywhere.drop_nonfinite(by="row")) == 9
    with pytest.raises(ValueError, match="every one of the 12 rows"):
        JointDemos(**_arrays(bad_rows={"rewards": list(range(12))}), validate=False).drop_nonfinite()
