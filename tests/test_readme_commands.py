"""Every shell command in the README and in the guides that took the README's earlier commands (docs/guides/own_task.md,
then docs/guides/zoo.md) runs as written (in that order, in one working folder), with small
training budgets appended: the command line's lines, and the rl-zoo3 lines for every algorithm the zoo section names
(``train``, ``enjoy`` and ``record-video`` each). The budgets of the claims are measured by ``benchmarks/``.
"""

from __future__ import annotations

import os
import pathlib
import re
import shlex
import shutil

import pytest

from sb3_decairl import registry

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
OWN_TASK_GUIDE = ROOT / "docs" / "guides" / "own_task.md"
#: the pages whose shell commands run here, in this order: the README (install, quickstart, tests, record / train /
#: evaluate), then the guides that hold what moved out of it (the own task's commands, then the rl-zoo3 lines)
DOCUMENTED = (README, OWN_TASK_GUIDE, ROOT / "docs" / "guides" / "zoo.md")
ZOO_ALGOS = tuple(a.key for a in registry.zoo_algorithms())  # sb3_decairl.zoo.ZOO_ALGOS
#: small generator settings per zoo algorithm (their own argument names)
SMALL_PARAMS = {
    "dec_airl": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
    "dec_ppo": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1"],
    "ma_airl": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
    "dec_gail": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
    "co_gail": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64", "bc_epochs:1"],
    "bc": ["n_envs:2", "bc_batch_size:64"],
    "supersuit_ppo": ["n_envs:2", "n_steps:32", "batch_size:64", "n_epochs:1", "demo_batch_size:64"],
}


def readme_commands() -> list[list[str]]:
    """The shell commands of the README and the guides (:data:`DOCUMENTED`), in order: continuation lines joined,
    comments dropped."""
    commands = []
    blocks = [b for page in DOCUMENTED for b in re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S)]
    for block in blocks:
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" # ")[0].strip()
            if line and not line.startswith("#"):
                commands.append(shlex.split(line))
    return commands


def _with_small_budget(args: list[str]) -> list[str]:
    """``args`` with options appended that shrink its work (argparse takes the last value of a repeated option)."""
    if args[0] == "sb3-decairl":
        extra = {"record": ["--pairs", "600"], "train": ["--timesteps", "1024", "--n-envs", "4", "--no-progress"],
                 "evaluate": ["--episodes", "4"], "quickstart": ["--pairs", "600", "--timesteps", "2048", "--episodes", "4"]}
        return args + extra[args[1]]
    command = args[3]
    algo = args[args.index("--algo") + 1]
    if command == "enjoy":
        return args + ["-n", "250"]  # more than one episode of the line (100 steps)
    if command == "record-video":
        return args + ["-n", "20"]
    small = ["-n", "256", "--eval-freq", "-1", "-params", *SMALL_PARAMS[algo]]
    if "-optimize" in args:
        small = ["-n", "128", "--n-trials", "4", "--eval-episodes", "1", "--pruner", "none", "--no-optim-plots",
                 "-params", "n_envs:2", "--search-space", "n_steps:[16]", "batch_size:[32]", "n_epochs:[1]"]
    if "Feeding" in args[args.index("--env") + 1]:
        small = ["-n", "32", "--eval-freq", "-1", "-params", "n_envs:1", "n_steps:32", "batch_size:32", "n_epochs:1"]
    return args + small


def _run(args: list[str]) -> None:
    """One README command, through the entry point it names."""
    if args[0] == "sb3-decairl":
        from sb3_decairl.cli import main

        main(args[1:])
    elif args[:3] == ["python", "-m", "sb3_decairl.zoo"]:
        from sb3_decairl.zoo import main

        main(args[3:])
    else:
        raise AssertionError(f"the test does not know how to run {shlex.join(args)}")


def _zoo_has_trial_id() -> bool:
    """Whether the installed rl-zoo3 has ``--trial-id`` (newer than the imitation lane's 2.2.1; docs/guides/zoo.md says so)."""
    import inspect

    import rl_zoo3.train

    return "--trial-id" in inspect.getsource(rl_zoo3.train)


def _runnable(args: list[str]) -> bool:
    """Commands the test runs here: not the install and test lines themselves, the PostgreSQL lines only where a
    server is named (their USER:PASSWORD@HOST is a placeholder), ``--trial-id`` where rl-zoo3 has it."""
    text = shlex.join(args)
    if "--trial-id" in args and not _zoo_has_trial_id():
        return False
    return not (args[0] == "pip" or args[:3] == ["python", "-m", "pytest"] or "postgresql" in text)


def own_task_package(folder: pathlib.Path) -> None:
    """``mytask``, the package the "Your own task" guide's commands name: the guide's env and expert, registered
    as the guide says."""
    block = next(b for b in re.findall(r"```python\n(.*?)```", OWN_TASK_GUIDE.read_text(), flags=re.S) if "class LampTeam" in b)
    definitions = block[: block.index("demos = JointDemos.record")]
    (folder / "mytask").mkdir()
    (folder / "mytask" / "__init__.py").write_text(
        definitions + "\nimport gymnasium\nfrom sb3_decairl.common.joint_env import JointEnv\n\n"
        "def make_expert(venv):\n    return expert\n\n"
        "if 'mytask/LampTeam-v0' not in gymnasium.registry:\n"
        "    gymnasium.register('mytask/LampTeam-v0', entry_point=lambda **kw: JointEnv(LampTeam(**kw)))\n"
    )


@pytest.fixture()
def workdir(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "zoo_configs", tmp_path / "zoo_configs")
    own_task_package(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_names_its_commands():
    commands = readme_commands()
    assert commands[0] == ["pip", "install", "-e", ".", "&&", "sb3-decairl", "quickstart"]  # the main job
    assert commands[1] == ["pip", "install", "-e", ".[test]", "&&", "python", "-m", "pytest", "-q"]  # .ci/run's
    zoo = [c for c in readme_commands() if c[:3] == ["python", "-m", "sb3_decairl.zoo"]]
    assert {c[3] for c in zoo} == {"train", "enjoy", "record-video"}
    assert all("--num-threads" in c and c[c.index("--num-threads") + 1] == "1" for c in zoo)


def test_every_readme_command_runs_in_order(workdir, capsys):
    pytest.importorskip("rl_zoo3")
    ran = []
    for args in readme_commands():
        if "&&" in args:  # the set-up lines: what follows the install is a command of its own
            args = args[args.index("&&") + 1 :]
        if not _runnable(args):
            continue
        _run(_with_small_budget(args))
        ran.append(shlex.join(args))
    out = capsys.readouterr().out
    assert any(c.startswith("sb3-decairl evaluate") for c in ran) and "lba_reachable_robot" in out
    assert (workdir / "dec_airl_onion.zip").is_file() and (workdir / "evaluation.json").is_file()
    assert sorted((workdir / "videos").glob("*.mp4")), "record-video wrote no MP4"
    assert len(ran) >= 10, ran


@pytest.mark.parametrize("algo", [a for a in ZOO_ALGOS if a != "dec_airl"])
def test_the_zoo_lines_run_for_every_algorithm(algo, workdir, capsys, monkeypatch):
    """The README's ``train`` / ``enjoy`` / ``record-video`` lines with another ``--algo`` (and its own config)."""
    pytest.importorskip("rl_zoo3")
    import sb3_decairl.zoo as zoo
    from sb3_decairl.tasks import record_onion_demos

    masked = []
    give_masks = zoo.with_env_action_masks

    def spy(model, env):
        masked.append(zoo._env_has_masks(env) and zoo._model_takes_masks(model))
        return give_masks(model, env)

    monkeypatch.setattr(zoo, "with_env_action_masks", spy)
    record_onion_demos(n_pairs=600, seed=0).save(workdir / "onion_demos.npz")
    lines = [c for c in readme_commands() if c[:3] == ["python", "-m", "sb3_decairl.zoo"] and "dec_airl" in c
             and "OnionSorting" in shlex.join(c) and "-optimize" not in c]
    assert [c[3] for c in lines] == ["train", "enjoy", "record-video"]
    for args in lines:
        args = [a.replace("dec_airl", algo) for a in args]
        _run(_with_small_budget(args))
    out = capsys.readouterr().out
    assert [line for line in out.splitlines() if line.startswith("Episode Length")], out[-800:]
    # the loaded team acted with the env's masks in enjoy and record-video (SuperSuit's PPO has none: docs/guides/baselines.md)
    assert masked == [algo != "supersuit_ppo"] * 2
    assert sorted((workdir / "videos").glob("*.mp4"))


def _zoo_takes_env_kwargs_from_configs() -> bool:
    """Whether the installed rl-zoo3 takes a config entry's ``env_kwargs`` for the env (newer than the imitation
    lane's 2.2.1, which hands them to the algorithm; docs/guides/zoo.md says so)."""
    import inspect

    import rl_zoo3.exp_manager

    return 'if "env_kwargs" in hyperparams.keys():' in inspect.getsource(rl_zoo3.exp_manager)


def test_the_postgresql_lines_run_where_a_server_is_named(workdir):
    url = os.environ.get("SB3_DECAIRL_TEST_POSTGRES_URL")
    if not url:
        pytest.skip("SB3_DECAIRL_TEST_POSTGRES_URL is not set (.ci/run starts a PostgreSQL server and sets it)")
    pytest.importorskip("rl_zoo3")
    if not _zoo_takes_env_kwargs_from_configs():
        pytest.skip("this rl-zoo3 passes the feeding entry's env_kwargs to the algorithm (2.2.1; docs/guides/zoo.md says so)")
    pytest.importorskip("psycopg")
    import uuid

    import optuna

    placeholder = "postgresql+psycopg://USER:PASSWORD@HOST:5432/DB"
    lines = [c for c in readme_commands() if placeholder in c]
    assert [c[0] for c in lines] == ["optuna", "python"]
    study = f"readme_{uuid.uuid4().hex[:8]}"
    create, train = ([a.replace(placeholder, url).replace("dec_airl_feeding", study) for a in c] for c in lines)
    assert create[:2] == ["optuna", "create-study"]
    optuna.create_study(storage=url, study_name=study, direction=create[create.index("--direction") + 1])
    _record_small_feeding_demos(workdir / "feeding_demos.npz")
    _run(train + ["-n", "64", "--n-trials", "1", "--eval-episodes", "1", "--pruner", "none", "--no-optim-plots",
                  "-params", "n_envs:1", "--search-space", "n_steps:[32]", "batch_size:[32]", "n_epochs:[1]"])
    assert len(optuna.load_study(study_name=study, storage=url).trials) == 1


def _record_small_feeding_demos(path: pathlib.Path) -> None:
    """A few hundred feeding pairs, recorded the way ``zoo_configs/dec_airl.yml`` says."""
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=300, seed=0).save(path)
