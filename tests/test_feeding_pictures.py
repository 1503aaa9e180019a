"""benchmarks/feeding_pictures.py: a strip shows each policy's median-reward episode, not whichever a seed gives."""

import pytest

pytest.importorskip("pybullet")


@pytest.fixture()
def feeding_pictures():
    import benchmarks.feeding_pictures

    return benchmarks.feeding_pictures


@pytest.mark.parametrize(
    ("rewards", "expected_seed"),
    [
        ([151.0, -94.5, 68.5], 12),  # sorted: -94.5 (11), 68.5 (12), 151.0 (10)
        ([5.0, 1.0, 3.0, 2.0], 13),  # even count: the lower middle (2.0 at seed 13)
        ([7.0], 10),
    ],
)
def test_median_episode_seed_picks_the_median_reward(feeding_pictures, monkeypatch, rewards, expected_seed):
    calls = []

    def fake_episode(policy_of, seed, offset, render=True):
        calls.append((seed, offset, render))
        return [], rewards[seed - 10]

    monkeypatch.setattr(feeding_pictures, "episode", fake_episode)
    seed, seen = feeding_pictures.median_episode_seed(object(), range(10, 10 + len(rewards)), 0.1)
    assert seed == expected_seed
    assert seen == rewards
    assert calls == [(10 + i, 0.1, False) for i in range(len(rewards))]  # measured without rendering


def test_rejects_a_negative_median_count(feeding_pictures):
    with pytest.raises(ValueError, match="--median-of"):
        feeding_pictures.main(["--median-of", "-1"])
