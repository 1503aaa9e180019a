"""A file loads whatever trained it: learning-rate and clip-range schedules (ending at 0 too) come back as schedules
and pass the argument checks, and rl-zoo3's ``custom_objects`` are honoured."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer
from sb3_decairl.cli import main
from sb3_decairl.persistence.values import SampledSchedule, schedule_to_json, value_from_json
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

ONION = "sb3_decairl/OnionSorting-v0"
#: what rl-zoo3's enjoy and record_video pass to ``load``
ZOO_CUSTOM_OBJECTS = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}


def linear_to_zero(start):
    return lambda progress_remaining: start * progress_remaining


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(300)


def test_schedules_are_stored_by_their_values_and_come_back_exactly_when_linear():
    data, approximate = schedule_to_json(linear_to_zero(1e-3), "learning_rate")
    restored = value_from_json(data, "learning_rate")
    assert isinstance(restored, SampledSchedule) and not approximate
    for p in (1.0, 0.77, 0.5, 0.013, 0.0):
        assert restored(p) == pytest.approx(1e-3 * p, rel=1e-9, abs=1e-15)
    assert schedule_to_json(lambda _: 0.2, "clip_range") == (0.2, False)  # a constant callable is a number
    assert schedule_to_json(3e-4, "learning_rate") == (3e-4, False)
    _, approximate = schedule_to_json(lambda p: p**3, "learning_rate")
    assert approximate  # a curve between the points is flagged (the save warns)
    with pytest.raises(ValueError, match="non-finite"):
        schedule_to_json(lambda p: float("nan"), "learning_rate")


def _trainer_with_schedules_to_zero(algo, demos):
    kwargs = {"seed": 0, "n_steps": 16, "batch_size": 16, "learning_rate": linear_to_zero(1e-3),
              "clip_range": linear_to_zero(0.2)}
    env = ONION if algo == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
    return algorithm_class(algo)(env, demos, **kwargs)


@pytest.mark.parametrize("algo", sorted(set(ALGORITHMS) - {"bc"}))  # BC trains no generator
def test_a_schedule_that_ends_at_zero_is_saved_and_loaded_as_a_schedule(algo, demos, tmp_path):
    trainer = _trainer_with_schedules_to_zero(algo, demos).learn(64)
    algo_of = trainer.gen_algo
    assert algo_of._current_progress_remaining <= 0.3  # trained to (or past) the end of its budget
    trainer.save(tmp_path / "m.zip")
    for loaded in (type(trainer).load(tmp_path / "m.zip"), load_trainer(tmp_path / "m.zip")):
        generator = loaded.gen_algo
        for name in ("learning_rate", "clip_range"):
            schedule = getattr(generator, name)
            assert callable(schedule), name
            assert schedule(1.0) == pytest.approx(getattr(algo_of, name)(1.0))
            assert schedule(0.0) == pytest.approx(0.0, abs=1e-15)
        np.testing.assert_array_equal(loaded.predict(demos.obs[:20], deterministic=True)[0],
                                      trainer.predict(demos.obs[:20], deterministic=True)[0])


def test_the_command_line_evaluates_a_file_whose_schedules_ended_at_zero(demos, tmp_path, capsys):
    _trainer_with_schedules_to_zero("dec_airl", demos).learn(64).save(tmp_path / "m.zip")
    main(["evaluate", str(tmp_path / "m.zip"), "--episodes", "2", "--json", ""])
    assert "lba_reachable_robot" in capsys.readouterr().out


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_rl_zoo_custom_objects_are_honoured(algo, demos, tmp_path):
    env = ONION if algo == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
    algorithm_class(algo)(env, demos, seed=0, n_steps=16, batch_size=16).save(tmp_path / "m.zip")
    loaded = algorithm_class(algo).load(tmp_path / "m.zip", custom_objects=dict(ZOO_CUSTOM_OBJECTS))
    generator = loaded.gen_algo
    assert generator.learning_rate == 0.0
    assert generator.clip_range(0.5) == 0.0
