"""Hyperparameter sweep of DecPPO or DecAIRL on one domain with rl-zoo3's ``-optimize`` (Optuna).

Run, for example (20 trials of 200k env steps on the feeding scene)::

    python -m benchmarks.zoo_sweep --algo dec_airl --domain feeding --n-trials 20 --timesteps 200000
    python -m benchmarks.zoo_sweep --algo dec_ppo --domain onion --n-trials 20 --timesteps 100000

It runs ``python -m sb3_decairl.zoo train --algo ALGO --env ENV --conf-file zoo_configs/ALGO.yml
-optimize ...`` in this process against an Optuna RDB storage (SQLite by default,
``sqlite:///<output-dir>/zoo_sweep_<algo>_<domain>.db``), so the sweep can be stopped and resumed,
or spread over machines by passing the same ``--storage postgresql+psycopg://...`` and ``--study-name``
on each. DecAIRL's demonstrations are recorded from the domain's expert first (the optimal onion
team, or the scripted feeding expert) unless ``--demos`` is given. The objective is the zoo's own
evaluation reward (mean episode reward of the learned team over ``--eval-episodes`` episodes, with the
env's action masks on the onion line), reported ``--n-evaluations`` times per trial.

Afterwards it writes to ``--output-dir`` (default ``benchmarks/results/``):

- ``zoo_sweep_<algo>_<domain>.csv``: the study (``study.trials_dataframe()``, one row per trial);
- ``zoo_sweep_<algo>_<domain>_best.png``: the best trial's learning curve (its evaluations against env
  steps), with every other trial's in grey;
- ``zoo_sweep_<algo>_<domain>.json``: budget, trial counts, the best trial's value, parameters and
  curve, wall-clock time;
- ``zoo_sweep_<algo>_<domain>.db``: the study itself (with the default SQLite storage).

``--report`` runs no trial and writes these files from the study as it stands (a sweep stopped part way; a trial
cut short stays ``RUNNING`` in the study and is counted as such).

The zoo's own outputs (monitor files, its report) go to ``--log-folder`` (default ``logs/``, not committed).

The learning curves come from the study itself (each evaluation is an Optuna intermediate value), so
they are there for trials run on any machine of a shared study.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.figures import finish_reward_curves
from benchmarks.repo_paths import ROOT, display_path

RESULTS = ROOT / "benchmarks" / "results"
DOMAINS = {"onion": "sb3_decairl/OnionSorting-v0", "feeding": "sb3_decairl/Feeding-v0"}
ALGOS = ("dec_ppo", "dec_airl")


def record_demos(domain: str, n_pairs: int, path: Path, seed: int = 0) -> Path:
    """Record ``n_pairs`` expert state-action pairs on ``domain`` to ``path`` (``.npz``).

    :param domain: ``"onion"`` (the optimal team by value iteration) or ``"feeding"`` (the scripted expert)
    :param n_pairs: number of joint state-action pairs
    :param path: output file
    :param seed: seed of the envs
    """
    if n_pairs < 1:
        raise ValueError(f"n_pairs must be >= 1, got {n_pairs}")
    if domain == "onion":
        from sb3_decairl.tasks import record_onion_demos

        demos = record_onion_demos(n_pairs=n_pairs, seed=seed)
    elif domain == "feeding":
        from sb3_decairl.demos import JointDemos
        from sb3_decairl.common.joint_env import make_joint_vec_env
        from sb3_decairl.envs.feeding import FeedingEnv
        from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

        venv = make_joint_vec_env(FeedingEnv, n_envs=4, seed=seed)
        demos = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=n_pairs, seed=seed)
        venv.close()
    else:
        raise ValueError(f"domain must be one of {sorted(DOMAINS)}, got {domain!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    demos.save(path)
    return path


def learning_curve(trial: Any, n_timesteps: int, n_evaluations: int) -> tuple[list[int], list[float]]:
    """A trial's evaluations (Optuna intermediate values) against env steps.

    The zoo evaluates every ``n_timesteps // n_evaluations`` steps and reports evaluation ``k`` as step ``k``.

    :param trial: a ``FrozenTrial``
    :param n_timesteps: env steps per trial
    :param n_evaluations: evaluations per trial
    """
    steps = sorted(trial.intermediate_values)
    every = n_timesteps / n_evaluations
    return [int(round(k * every)) for k in steps], [float(trial.intermediate_values[k]) for k in steps]


def plot_curves(study: Any, best: Any, n_timesteps: int, n_evaluations: int, title: str, path: Path) -> None:
    """The best trial's learning curve, the others' in grey, to ``path`` (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    label = "every other trial"
    for trial in study.trials:
        if trial.number != best.number and trial.intermediate_values:
            x, y = learning_curve(trial, n_timesteps, n_evaluations)
            ax.plot(x, y, color="0.75", lw=1, marker=".", label=label)
            label = None
    x, y = learning_curve(best, n_timesteps, n_evaluations)
    ax.plot(x, y, color="C0", lw=2, marker="o", label=f"best trial {best.number} ({best.value:.2f})")
    finish_reward_curves(fig, ax, title, path, legend_size=8)


def _display_storage(storage: str) -> str:
    if storage.startswith("sqlite:///"):
        return "sqlite:///" + display_path(storage[len("sqlite:///"):])
    # a server URL may carry a password: keep only the dialect
    return storage.split("://", 1)[0] + "://..."


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="rl-zoo3 -optimize sweep of dec_ppo / dec_airl on one domain")
    parser.add_argument("--algo", choices=ALGOS, default="dec_airl")
    parser.add_argument("--domain", choices=sorted(DOMAINS), default="onion")
    parser.add_argument("--n-trials", type=int, default=20, help="trials run by this process")
    parser.add_argument("--timesteps", type=int, default=100_000, help="env steps per trial")
    parser.add_argument("--n-evaluations", type=int, default=10, help="evaluations (curve points, pruning) per trial")
    parser.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation")
    parser.add_argument("--n-envs", type=int, default=None, help="training envs (default: the config's)")
    parser.add_argument("--sampler", default="tpe", choices=("tpe", "random", "auto"))
    parser.add_argument("--pruner", default="median", choices=("median", "halving", "none"))
    parser.add_argument("--storage", default=None, help="Optuna storage URL (default: SQLite in --output-dir)")
    parser.add_argument("--study-name", default=None, help="default: <algo>_<domain>")
    parser.add_argument("--demos", default=None, help="DecAIRL demonstrations .npz (default: record them)")
    parser.add_argument("--demo-pairs", type=int, default=20_000, help="expert pairs to record for DecAIRL")
    parser.add_argument("--output-dir", default=str(RESULTS))
    parser.add_argument("--log-folder", default="logs", help="the zoo's log folder (monitor files, its own report)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--search-space", nargs="+", default=[], help="name:value overrides (sb3_decairl.zoo_samplers)")
    parser.add_argument("--report", action="store_true",
                        help="run no trial: write the CSV, PNG and JSON of the study as it stands (a stopped sweep)")
    args = parser.parse_args(argv)
    for name in ("n_trials", "timesteps", "n_evaluations", "eval_episodes", "demo_pairs"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.n_envs is not None and args.n_envs < 1:
        raise ValueError(f"--n-envs must be >= 1, got {args.n_envs}")
    if args.n_evaluations > args.timesteps:
        raise ValueError(f"--n-evaluations ({args.n_evaluations}) cannot exceed --timesteps ({args.timesteps})")
    return args


def _budget(args: argparse.Namespace) -> dict[str, Any]:
    """What every trial of a study must share, kept in the study (its user attributes) so that a resumed sweep is
    checked against it and ``--report`` describes the trials as they ran."""
    return {"n_timesteps": args.timesteps, "n_evaluations": args.n_evaluations, "eval_episodes": args.eval_episodes,
            "sampler": args.sampler, "pruner": args.pruner, "search_space_overrides": list(args.search_space),
            "sweep_n_envs": args.n_envs}


def _budget_from_study(args: argparse.Namespace, study: Any) -> None:
    """Take the study's own budget over the command line's (``--report``); a study from before a key was kept
    leaves the command line's value."""
    names = {"n_timesteps": "timesteps", "search_space_overrides": "search_space", "sweep_n_envs": "n_envs"}
    for key in _budget(args):
        if key in study.user_attrs:
            setattr(args, names.get(key, key), study.user_attrs[key])


def _existing_study(optuna: Any, storage: str, study_name: str, default_sqlite: bool) -> Any:
    """The study ``--report`` reads, which must exist (loading a missing one would create an empty database)."""
    if default_sqlite and not Path(storage.removeprefix("sqlite:///")).exists():
        raise ValueError(f"--report: no sweep database {_display_storage(storage)} (run the sweep first)")
    try:
        return optuna.load_study(study_name=study_name, storage=storage)
    except KeyError:
        raise ValueError(f"--report: no study {study_name!r} in {_display_storage(storage)}") from None


def trial_counts(states: list[str]) -> str:
    """The trials as the figure's title counts them: those that ran to their end or were pruned, then the rest
    (failed or cut, which have no curve) apart, so a cut trial does not pass for one of the sweep's trials."""
    finished = [s for s in states if s in ("COMPLETE", "PRUNED")]
    text = f"{len(finished)} trials ({finished.count('PRUNED')} pruned)"
    others = len(states) - len(finished)
    return text + (f", {others} failed or cut not drawn" if others else "")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the sweep and write the CSV, the PNG and the JSON; return the JSON's content.

    :param argv: command-line arguments (default ``sys.argv[1:]``)
    """
    args = parse_args(argv)
    import optuna
    import torch

    from sb3_decairl.zoo import main as zoo_main

    torch.set_num_threads(1)
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"zoo_sweep_{args.algo}_{args.domain}"
    storage = args.storage or f"sqlite:///{out / (stem + '.db')}"
    study_name = args.study_name or f"{args.algo}_{args.domain}"
    env_id = DOMAINS[args.domain]
    start = time.perf_counter()
    timings: dict[str, float] = {}

    params = []
    if args.n_envs is not None:
        params.append(f"n_envs:{args.n_envs}")
    if args.algo == "dec_airl" and not args.report:
        demos = Path(args.demos) if args.demos else out / f"zoo_sweep_{args.domain}_demos.npz"
        if not demos.exists():
            t = time.perf_counter()
            record_demos(args.domain, args.demo_pairs, demos, seed=args.seed)
            timings["demo_recording_s"] = time.perf_counter() - t
        # relative to the working directory: the zoo keeps it in the study, which must not hold this machine's paths
        params.append(f"demos:{os.path.relpath(demos)!r}")

    if args.report:
        study = _existing_study(optuna, storage, study_name, args.storage is None)
        _budget_from_study(args, study)
    else:
        study = optuna.create_study(storage=storage, study_name=study_name, direction="maximize", load_if_exists=True)
        for key, value in _budget(args).items():
            if study.user_attrs.get(key, value) != value:
                raise ValueError(f"study {study_name!r} was run with {key}={study.user_attrs[key]}, not {value}")
            study.set_user_attr(key, value)
        if study.user_attrs.get("env_id", env_id) != env_id:
            raise ValueError(f"study {study_name!r} was run on {study.user_attrs['env_id']}, not {env_id}")
        study.set_user_attr("env_id", env_id)
    # a resumed study gets a seed of its own: the sampler (and the trials' envs) seeded as in the first run would draw
    # the first run's start points again, so a stopped and resumed sweep repeated its trials
    seed = None if args.report else args.seed + len(study.trials)

    if not args.report:
        zoo_args = ["train", "--algo", args.algo, "--env", env_id, "--conf-file",
                    str(ROOT / "zoo_configs" / f"{args.algo}.yml"), "-optimize", "--n-trials", str(args.n_trials),
                    "-n", str(args.timesteps), "--n-evaluations", str(args.n_evaluations),
                    "--eval-episodes", str(args.eval_episodes), "--sampler", args.sampler, "--pruner", args.pruner,
                    "--storage", storage, "--study-name", study_name, "--no-optim-plots", "--num-threads", "1",
                    "--seed", str(seed), "-f", args.log_folder]
        if params:
            zoo_args += ["-params", *params]
        if args.search_space:
            zoo_args += ["--search-space", *args.search_space]
        t = time.perf_counter()
        zoo_main(zoo_args)
        timings["sweep_s"] = time.perf_counter() - t

    study = optuna.load_study(study_name=study_name, storage=storage)
    states = [t.state.name for t in study.trials]
    csv = out / f"{stem}.csv"
    study.trials_dataframe().to_csv(csv, index=False)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE and np.isfinite(t.value)]
    if not complete:
        raise RuntimeError(f"no trial of study {study_name!r} completed with a finite value (states: {states})")
    best = max(complete, key=lambda t: t.value)
    png = out / f"{stem}_best.png"
    plot_curves(study, best, args.timesteps, args.n_evaluations,
                f"{args.algo} on {env_id}, {args.timesteps} env steps per trial\n{trial_counts(states)}\n"
                f"objective: mean reward of {args.eval_episodes} evaluation episodes, {args.n_evaluations} evaluations per trial",
                png)
    steps, rewards = learning_curve(best, args.timesteps, args.n_evaluations)
    path = out / f"{stem}.json"
    if args.report:  # the sweep's own times stay as its last run wrote them
        earlier = json.loads(path.read_text()).get("timings", {}) if path.exists() else {}
        timings = {**earlier, "report_s": time.perf_counter() - start}
    else:
        timings["total_s"] = time.perf_counter() - start
    result = {
        "algo": args.algo,
        "env_id": env_id,
        "study_name": study_name,
        "storage": _display_storage(storage),
        "budget": {"n_trials_this_run": 0 if args.report else args.n_trials, "timesteps_per_trial": args.timesteps,
                   "n_evaluations": args.n_evaluations, "eval_episodes": args.eval_episodes,
                   "sampler": args.sampler, "pruner": args.pruner, "seed": args.seed, "seed_this_run": seed,
                   "search_space_overrides": args.search_space},
        "trials": {state: states.count(state) for state in sorted(set(states))},
        "best": {"number": best.number, "value": float(best.value), "params": best.params,
                 "user_attrs": best.user_attrs, "curve": {"steps": steps, "mean_reward": rewards}},
        "files": {"csv": display_path(csv), "png": display_path(png)},
        "timings": timings,
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "torch_threads": 1},
    }
    tmp = path.with_name(path.stem + ".tmp.json")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=2, default=str)
    os.replace(tmp, path)
    print(f"best trial {best.number}: {best.value:.3f} {best.params}")
    print(f"wrote {csv}, {png} and {path} in {time.perf_counter() - start:.1f}s")
    return result


if __name__ == "__main__":
    main()
