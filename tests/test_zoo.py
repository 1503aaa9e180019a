"""The rl-zoo3 route: `python -m sb3_decairl.zoo train|enjoy|record-video --algo dec_ppo|dec_airl ...`."""

import importlib.abc
import pathlib
import sys

import numpy as np
import pytest

pytest.importorskip("rl_zoo3")
optuna = pytest.importorskip("optuna")

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common import compat  # noqa: E402
from sb3_decairl.tasks import record_onion_demos  # noqa: E402
from sb3_decairl.zoo import (  # noqa: E402
    _import_zoo,
    env_action_masks,
    main,
    mask_aware_eval_callback,
    mask_aware_trial_eval_callback,
    register_zoo_algos,
    with_env_action_masks,
)
from sb3_decairl.zoo_samplers import reset_search_space  # noqa: E402

CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "zoo_configs"
ONION = "sb3_decairl/OnionSorting-v0"
FEEDING = "sb3_decairl/Feeding-v0"
#: a search space small enough for a trial of a second (the study still records every parameter)
TINY_SPACE = ["--search-space", "n_steps:[16]", "batch_size:[32]", "n_epochs:[1]", "net_arch:['64']"]
TINY_AIRL_SPACE = [*TINY_SPACE, "demo_batch_size:[64]", "reward_hid_sizes:['64']", "n_disc_updates_per_round:[1,2]"]


@pytest.fixture(autouse=True)
def _default_search_space():
    reset_search_space()
    yield
    reset_search_space()


def test_algorithms_samplers_and_callbacks_are_registered():
    import rl_zoo3
    import rl_zoo3.enjoy
    import rl_zoo3.exp_manager
    import rl_zoo3.hyperparams_opt

    register_zoo_algos()
    assert rl_zoo3.ALGOS["dec_ppo"] is DecPPO
    assert rl_zoo3.exp_manager.ALGOS["dec_airl"] is DecAIRL
    assert rl_zoo3.enjoy.ALGOS["dec_airl"] is DecAIRL
    for module in (rl_zoo3.hyperparams_opt, rl_zoo3.exp_manager):
        tables = compat.zoo_hyperparameter_tables(module)  # samplers, and converters from rl-zoo3 2.3 on
        assert tables and all({"dec_ppo", "dec_airl"} <= set(table) for table in tables)
        assert "ppo" in module.HYPERPARAMS_SAMPLER  # the zoo's own stay
    assert rl_zoo3.exp_manager.TrialEvalCallback is mask_aware_trial_eval_callback()
    assert rl_zoo3.exp_manager.EvalCallback is mask_aware_eval_callback()


def test_a_missing_dependency_of_the_zoo_is_named(monkeypatch):
    """rl-zoo3 2.9 imports `requests` (undeclared by it): the error must say so, not 'not installed'."""

    class NoRequests(importlib.abc.MetaPathFinder):
        """As in a fresh venv: `requests` is not installed."""

        def find_spec(self, name, path=None, target=None):
            if name == "requests" or name.startswith("requests."):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None

    for name in [n for n in sys.modules if n in ("rl_zoo3.enjoy", "rl_zoo3.load_from_hub", "requests") or n.startswith("requests.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setattr(sys, "meta_path", [NoRequests(), *sys.meta_path])
    with pytest.raises(ImportError) as info:
        _import_zoo()
    assert info.value.name == "requests"
    assert "'requests'" in str(info.value) and "rl_zoo3.enjoy" in str(info.value)
    assert "not installed" not in str(info.value)


def _saved_model(log_dir: pathlib.Path, algo: str) -> pathlib.Path:
    found = sorted(log_dir.glob(f"{algo}/*/*.zip"))
    assert found, f"no model saved under {log_dir / algo}"
    return found[0]


def test_zoo_trains_dec_ppo_on_the_onion_line(tmp_path):
    main(["train", "--algo", "dec_ppo", "--env", ONION, "--conf-file", str(CONFIGS / "dec_ppo.yml"),
          "-n", "512", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0",
          "-params", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"])
    model = DecPPO.load(_saved_model(tmp_path, "dec_ppo"))
    assert model.agent_layout.agents == ["robot", "human"]


def test_zoo_trains_dec_airl_on_the_onion_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    main(["train", "--algo", "dec_airl", "--env", ONION, "--conf-file", str(CONFIGS / "dec_airl.yml"),
          "-n", "512", "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1", "demo_batch_size:64"])
    trainer = DecAIRL.load(_saved_model(tmp_path / "logs", "dec_airl"))
    assert trainer.num_timesteps >= 512


# ---------------------------------------------------------------------- -optimize
def _optimize(tmp_path: pathlib.Path, algo: str, space: list[str], study: str, extra: tuple[str, ...] = ()) -> "optuna.Study":
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    main(["train", "--algo", algo, "--env", ONION, "--conf-file", str(CONFIGS / f"{algo}.yml"), "-optimize",
          "--n-trials", "2", "-n", "256", "--eval-episodes", "2", "--pruner", "none", "--no-optim-plots",
          "--storage", storage, "--study-name", study, "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", *extra, *space])
    return optuna.load_study(study_name=study, storage=storage)


def _check_trials(study: "optuna.Study", expected_params: set[str]) -> None:
    trials = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(trials) == 2, [t.state for t in study.trials]
    for trial in trials:
        assert expected_params <= set(trial.params), sorted(trial.params)
        assert np.isfinite(trial.value)
        # the objective is the zoo's evaluation: mean episode reward of the learned team, one report per evaluation
        assert list(trial.intermediate_values) == [1]
        assert trial.params["n_steps"] == 16 and trial.user_attrs["batch_size_used"] == 32
        assert "use_sde" not in trial.params  # discrete (masked) actions: no gSDE


def test_optimize_dec_ppo_on_the_onion_line(tmp_path):
    study = _optimize(tmp_path, "dec_ppo", TINY_SPACE, "dec_ppo_onion")
    _check_trials(study, {"learning_rate", "n_steps", "batch_size", "n_epochs", "clip_range", "ent_coef",
                          "gae_lambda", "gamma", "net_arch"})
    assert (tmp_path / "logs" / "dec_ppo").is_dir()


def test_optimize_dec_airl_on_the_onion_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    study = _optimize(tmp_path, "dec_airl", TINY_AIRL_SPACE, "dec_airl_onion")
    _check_trials(study, {"learning_rate", "n_steps", "disc_lr", "demo_batch_size", "n_disc_updates_per_round",
                          "gen_reward", "reward_hid_sizes"})
    for trial in study.trials:
        assert trial.params["gen_reward"] in ("airl", "softplus", "shaped")
        assert trial.params["n_disc_updates_per_round"] in (1, 2)


@pytest.mark.skipif(compat.ZOO_BEFORE_2_3, reason="rl-zoo3 < 2.3 (imitation lane): on-policy samplers get n_actions=0, so no gSDE search")
def test_optimize_dec_ppo_on_feeding_searches_gsde(tmp_path):
    """Box actions: gSDE is searched; the zoo's VecNormalize eval env syncs with DecPPO's training env."""
    pytest.importorskip("pybullet")
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    main(["train", "--algo", "dec_ppo", "--env", FEEDING, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-optimize",
          "--n-trials", "2", "-n", "64", "--eval-episodes", "1", "--pruner", "none", "--no-optim-plots",
          "--storage", storage, "--study-name", "feeding", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:1", *TINY_SPACE, "n_steps:[32]", "use_sde:[True]"])
    study = optuna.load_study(study_name="feeding", storage=storage)
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.COMPLETE] * 2
    for trial in study.trials:
        assert trial.params["use_sde"] is True and trial.params["sde_sample_freq"] in (-1, 4, 8, 16)
        assert -4.0 <= trial.params["log_std_init"] <= 1.0 and np.isfinite(trial.value)


@pytest.mark.skipif(compat.ZOO_BEFORE_2_3, reason="rl-zoo3 < 2.3 (imitation lane): no --trial-id")
def test_a_stored_trial_trains_again_with_its_parameters(tmp_path):
    """`--storage --study-name --trial-id` goes through our converter (HYPERPARAMS_CONVERTER)."""
    study = _optimize(tmp_path, "dec_ppo", [*TINY_SPACE, "activation_fn:['relu']"], "replay")
    main(["train", "--algo", "dec_ppo", "--env", ONION, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-n", "64",
          "--eval-freq", "-1", "--storage", f"sqlite:///{tmp_path / 'study.db'}", "--study-name", "replay",
          "--trial-id", "1", "-f", str(tmp_path / "replay"), "-params", "n_envs:2"])
    model = DecPPO.load(_saved_model(tmp_path / "replay", "dec_ppo"))
    params = study.trials[1].params
    assert model.n_steps == params["n_steps"] and model.lr_schedule(1.0) == pytest.approx(params["learning_rate"])
    assert model.policy.activation_fn.__name__ == "ReLU"


# ---------------------------------------------------------------------- masks at evaluation time
def _onion_vec_env(render_mode: str | None = None):
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env

    kwargs = {} if render_mode is None else {"render_mode": render_mode}
    return make_vec_env(lambda: gym.make(ONION, **kwargs), n_envs=1, seed=0)


def _invalid_endings(model, env, steps: int = 150) -> tuple[int, int]:
    obs = env.reset()
    episodes = invalid = 0
    for _ in range(steps):
        actions, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = env.step(actions)
        if dones[0]:
            episodes += 1
            invalid += any(agent.get("invalid", False) for agent in infos[0]["agents"].values())
    return episodes, invalid


def test_enjoy_and_record_video_give_the_model_the_envs_masks():
    """Without masks an (untrained) team soon takes an invalid action, which ends the episode in the sink."""
    model = DecPPO("DecMlpPolicy", _onion_vec_env(), seed=0)
    _, invalid_unmasked = _invalid_endings(model, _onion_vec_env())
    assert invalid_unmasked > 0
    env = _onion_vec_env()
    masked = with_env_action_masks(DecPPO("DecMlpPolicy", _onion_vec_env(), seed=0), env)
    episodes, invalid = _invalid_endings(masked, env)
    assert episodes >= 1 and invalid == 0
    assert env_action_masks(env).shape == (1, 12)


def test_the_zoo_evaluation_uses_the_masks(tmp_path):
    from stable_baselines3.common.callbacks import EvalCallback

    model = DecPPO("DecMlpPolicy", _onion_vec_env(), n_steps=16, batch_size=16, n_epochs=1, seed=0)
    lengths = {}
    for name, cls in (("plain", EvalCallback), ("masked", mask_aware_eval_callback())):
        callback = cls(_onion_vec_env(), n_eval_episodes=3, eval_freq=16, log_path=str(tmp_path / name), verbose=0)
        model.learn(16, callback=callback, reset_num_timesteps=True)
        lengths[name] = np.load(tmp_path / name / "evaluations.npz")["ep_lengths"].mean()
    assert lengths["masked"] > lengths["plain"], lengths


# ---------------------------------------------------------------------- enjoy / record-video
def _frames(path: pathlib.Path) -> list[np.ndarray]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]


def test_record_video_of_the_onion_team(tmp_path, monkeypatch):
    import sb3_decairl.zoo as zoo

    wrapped = []

    def spy(model, env):
        wrapped.append(zoo._env_has_masks(env))
        return with_env_action_masks(model, env)

    monkeypatch.setattr(zoo, "with_env_action_masks", spy)
    main(["train", "--algo", "dec_ppo", "--env", ONION, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-n", "128",
          "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1"])
    main(["record-video", "--algo", "dec_ppo", "--env", ONION, "-f", str(tmp_path / "logs"), "-n", "30",
          "-o", str(tmp_path / "videos"), "--seed", "0"])
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
    frames = _frames(videos[0])
    assert len(frames) >= 30 and frames[0].std() > 5
    assert wrapped == [True]  # the loaded model acted with the recorded env's masks


def test_enjoy_runs_the_onion_team_with_masks(tmp_path, capsys):
    main(["train", "--algo", "dec_ppo", "--env", ONION, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-n", "64",
          "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1"])
    capsys.readouterr()
    main(["enjoy", "--algo", "dec_ppo", "--env", ONION, "-f", str(tmp_path / "logs"), "-n", "150", "--no-render",
          "--env-kwargs", "render_mode:'rgb_array'"])
    out = capsys.readouterr().out
    lengths = [int(line.split()[-1]) for line in out.splitlines() if line.startswith("Episode Length")]
    assert lengths and min(lengths) > 3, out[-500:]


def test_record_video_of_the_feeding_team(tmp_path):
    pytest.importorskip("pybullet")
    main(["train", "--algo", "dec_ppo", "--env", FEEDING, "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-n", "32",
          "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:1", "n_steps:32", "batch_size:32", "n_epochs:1"])
    main(["record-video", "--algo", "dec_ppo", "--env", FEEDING, "-f", str(tmp_path / "logs"), "-n", "8",
          "-o", str(tmp_path / "videos")])
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
    frames = _frames(videos[0])
    assert len(frames) >= 8 and frames[0].std() > 5  # a picture of the scene, not a blank frame


def test_command_line_errors(monkeypatch):
    monkeypatch.setitem(sys.modules, "cv2", None)  # no OpenCV: enjoy cannot show rgb_array frames
    with pytest.raises(SystemExit, match="--no-render, or write an MP4 with"):
        main(["enjoy", "--algo", "dec_ppo", "--env", ONION, "--env-kwargs", "render_mode:'rgb_array'"])
    with pytest.raises(SystemExit, match="usage"):
        main(["fly"])
    with pytest.raises(ValueError, match="unknown search-space parameter 'n_step'"):
        main(["train", "--search-space", "n_step:[16]"])
    with pytest.raises(ValueError, match="train ... -optimize"):
        main(["enjoy", "--search-space", "n_steps:[16]"])
