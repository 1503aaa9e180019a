"""Is a study's best trial better than the ``zoo_configs/`` entry? Both trained side by side, several seeds.

An Optuna study (``zoo_sweep.py``) ranks each setting by one seed; before a trial's settings replace a
``zoo_configs/`` entry they are checked here on fresh seeds. For each seed, the zoo trains the entry as it is
(``python -m sb3_decairl.zoo train --algo ALGO --env ENV --conf-file zoo_configs/ALGO.yml``) and the entry with the
trial's parameters on top (the same command with ``--storage/--study-name/--trial-id``, as a user would load it),
for the study's own budget, and evaluates each with the zoo's evaluation callback (mean reward of
``--eval-episodes`` deterministic episodes every ``timesteps / n_evaluations`` env steps, masks on the onion line).
The figure compared is the **last** evaluation, at the end of the budget (no best-moment selection): median and worst
seed per arm.

    python -m benchmarks.zoo_entry_check --algo dec_ppo --domain feeding --seeds 1 2 3 --workers 2

The entry's YAML (``--conf-file``, default ``zoo_configs/ALGO.yml``) is read once and copied into the log folder, and
every run trains from that copy, so editing the file in the repository mid-check changes nothing. A runs file holds
one comparison: its runs carry the entry's hash, the trial and the budget, and a restart with another entry, trial or
budget is refused (``--name`` starts another comparison beside it). At the end each arm's seeds must have trained with
the same effective hyperparameters (as the zoo saved them), or nothing is reported.

Each run keeps the hyperparameters the zoo trained it with (its saved ``config.yml``, read without building any Python
object), so the results say what the entry was when it was checked. Each finished (arm, seed) run is appended to ``results/zoo_entry_check_<algo>_<domain>_runs.jsonl`` and skipped on
restart; ``--report`` writes ``zoo_entry_check_<algo>_<domain>.json`` / ``.png`` from that file. The zoo's logs and
models go to ``--log-folder`` (not committed).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.figures import finish_reward_curves
from benchmarks.repo_paths import ROOT, display_path
from benchmarks.zoo_sweep import DOMAINS, RESULTS, parse_args as sweep_args


def _study(algo: str, domain: str, results: Path) -> tuple[str, str, Any]:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    db = results / f"zoo_sweep_{algo}_{domain}.db"
    if not db.exists():  # loading a missing SQLite study would create an empty database
        raise ValueError(f"no study database {display_path(db)}: run python -m benchmarks.zoo_sweep --algo {algo} "
                         f"--domain {domain} first")
    storage = f"sqlite:///{os.path.relpath(db)}"
    name = f"{algo}_{domain}"
    try:
        return storage, name, optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise ValueError(f"no study {name!r} in {display_path(db)}") from None


def _complete(trial: Any) -> bool:
    return trial.state.name == "COMPLETE" and trial.value is not None and bool(np.isfinite(trial.value))


def best_trial(study: Any) -> Any:
    """The complete trial with the highest finite value."""
    complete = [t for t in study.trials if _complete(t)]
    if not complete:
        raise ValueError(f"study {study.study_name!r} has no complete trial")
    return max(complete, key=lambda t: t.value)


def chosen_trial(study: Any, number: int | None) -> Any:
    """Trial ``number`` of ``study`` (default: the best), which must be complete and loadable by ``--trial-id``."""
    if number is None:
        trial = best_trial(study)
    elif not 0 <= number < len(study.trials):
        raise ValueError(f"--trial {number}: study {study.study_name!r} has trials 0-{len(study.trials) - 1}")
    else:
        trial = study.trials[number]
        if not _complete(trial):
            raise ValueError(f"--trial {number} is {trial.state.name}, not a complete trial with a finite value")
    if trial.number == 0:
        raise ValueError("rl-zoo3's train skips --trial-id 0 (it tests the id for truth); trial 0 cannot be loaded")
    return trial


def zoo_loads_trials() -> bool:
    """Whether the installed rl-zoo3's ``train`` takes ``--trial-id`` (2.2.1, the imitation lane's, does not)."""
    import inspect

    from rl_zoo3.exp_manager import ExperimentManager

    return "trial_id" in inspect.signature(ExperimentManager.__init__).parameters


class _ZooConfigLoader(yaml.SafeLoader):
    """Reads the ``config.yml`` the zoo saves beside a run without building any Python object: its
    ``collections.OrderedDict`` becomes a dict, a ``!!python/tuple`` a list, a ``!!python/name:`` tag (an
    activation class) its dotted name; any other Python tag is refused."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    return {key: value for key, value in loader.construct_sequence(node.value[0], deep=True)}


def _tuple(loader: yaml.SafeLoader, node: yaml.Node) -> list[Any]:
    return loader.construct_sequence(node, deep=True)


def _python_name(loader: yaml.SafeLoader, suffix: str, node: yaml.Node) -> str:
    return suffix


def _refuse(loader: yaml.SafeLoader, suffix: str, node: yaml.Node) -> None:
    raise ValueError(f"config.yml holds a Python object (!!python/{suffix}); only dicts, lists, tuples, scalars and "
                     f"python/name tags are read")


_ZooConfigLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
_ZooConfigLoader.add_constructor("tag:yaml.org,2002:python/tuple", _tuple)
_ZooConfigLoader.add_multi_constructor("tag:yaml.org,2002:python/name:", _python_name)
_ZooConfigLoader.add_multi_constructor("tag:yaml.org,2002:python/", _refuse)


def read_zoo_config(path: Path) -> dict[str, Any]:
    """One ``config.yml`` of the zoo (see :class:`_ZooConfigLoader`)."""
    return yaml.load(Path(path).read_text(encoding="utf-8"), Loader=_ZooConfigLoader)


def _last_run_folder(log: Path) -> Path | None:
    """The zoo's folder of the newest run under ``log`` (the one holding its ``evaluations.npz``)."""
    found = sorted(Path(log).rglob("evaluations.npz"), key=lambda p: p.stat().st_mtime)
    return found[-1].parent if found else None


def used_hyperparams(log: Path) -> dict[str, Any] | None:
    """The hyperparameters the zoo trained the newest run under ``log`` with (its saved ``config.yml``), or ``None``."""
    folder = _last_run_folder(log)
    configs = sorted(folder.rglob("config.yml")) if folder is not None else []
    return read_zoo_config(configs[0]) if configs else None


def effective(hyperparams: dict[str, Any] | None, timesteps: int) -> dict[str, Any] | None:
    """What a run trained with: the saved hyperparameters with the budget it ran (the YAML's ``n_timesteps`` is
    overridden by ``-n``) and without ``sde_sample_freq`` where gSDE is off (unused then)."""
    if hyperparams is None:
        return None
    out = {**hyperparams, "n_timesteps": timesteps}
    if not out.get("use_sde", False):
        out.pop("sde_sample_freq", None)
    return out


def entry_hash(conf_file: Path, env_id: str) -> str:
    """sha256 of the entry of ``env_id`` in the YAML ``conf_file`` (canonical: keys sorted), to tell entries apart."""
    with open(conf_file, encoding="utf-8") as f:
        table = yaml.safe_load(f)
    if env_id not in table:
        raise ValueError(f"{display_path(conf_file)} has no entry {env_id!r}")
    return hashlib.sha256(yaml.safe_dump(table[env_id], sort_keys=True).encode()).hexdigest()


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Train one arm for one seed with the zoo in a subprocess; return its evaluations."""
    log = Path(job["log_folder"]) / f"{job['arm']}_seed{job['seed']}"
    cmd = [sys.executable, "-m", "sb3_decairl.zoo", "train", "--algo", job["algo"], "--env", job["env_id"],
           "--conf-file", job["conf_copy"], "-n", str(job["timesteps"]),
           "--eval-freq", str(job["timesteps"] // job["n_evaluations"]), "--eval-episodes", str(job["eval_episodes"]),
           "--seed", str(job["seed"]), "-f", str(log), "--num-threads", "1", "--verbose", "0"]
    if job["trial"] is not None:
        cmd += ["--storage", job["storage"], "--study-name", job["study_name"], "--trial-id", str(job["trial"])]
    params = ([f"demos:{job['demos']!r}"] if job["demos"] else []) + (
        [f"n_envs:{job['n_envs']}"] if job["n_envs"] else [])
    if params:
        cmd += ["-params", *params]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=os.getcwd(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{job['arm']} seed {job['seed']} failed:\n{proc.stderr[-3000:]}")
    folder = _last_run_folder(log)
    if folder is None:
        raise RuntimeError(f"{job['arm']} seed {job['seed']}: no evaluations.npz under {log}")
    with np.load(folder / "evaluations.npz", allow_pickle=False) as data:
        steps, results = data["timesteps"].tolist(), data["results"].mean(axis=1).tolist()
    return {"arm": job["arm"], "trial": job["trial"], "seed": job["seed"], "timesteps": job["timesteps"],
            "conf_file": job["conf_shown"], "entry_sha256": job["entry_sha256"],
            "steps": steps, "mean_reward": results, "final": results[-1], "final_step": steps[-1],
            "seconds": time.perf_counter() - start, "hyperparams": used_hyperparams(log)}


def check_one_comparison(runs: list[dict[str, Any]], entry_sha256: str, trial: int, timesteps: int, path: Path) -> None:
    """Refuse a runs file that holds runs of another entry, trial or budget than the comparison asked for."""
    for run in runs:
        asked = {"entry_sha256": entry_sha256, "timesteps": timesteps}
        if run["trial"] is not None:
            asked["trial"] = trial
        for key, value in asked.items():
            if run.get(key) != value:
                raise ValueError(f"{display_path(path)} holds runs with {key}={run.get(key)!r}, not {value!r} (another "
                                 f"entry, trial or budget): pass --name to start another comparison beside it")


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Median and worst final reward per arm over its seeds (in seed order), and the hyperparameters it trained with,
    which must be the same for every seed of an arm."""
    out: dict[str, Any] = {}
    for arm in sorted({r["arm"] for r in runs}):
        arm_runs = sorted((r for r in runs if r["arm"] == arm), key=lambda r: r["seed"])
        used = [effective(r.get("hyperparams"), r["timesteps"]) for r in arm_runs]
        for run, hyperparams in zip(arm_runs, used):
            if hyperparams is not None and used[0] is not None and hyperparams != used[0]:
                differ = sorted(k for k in set(hyperparams) | set(used[0]) if hyperparams.get(k) != used[0].get(k))
                raise ValueError(f"{arm}: seed {run['seed']} trained with other hyperparameters than seed "
                                 f"{arm_runs[0]['seed']} ({differ}); its runs are not one arm")
        finals = [r["final"] for r in arm_runs]
        out[arm] = {"seeds": [r["seed"] for r in arm_runs], "final_mean_reward": finals,
                    "median": float(np.median(finals)), "worst": float(np.min(finals)), "best": float(np.max(finals)),
                    "hyperparams": used[0]}
    return out


def plot(runs: list[dict[str, Any]], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for i, arm in enumerate(sorted({r["arm"] for r in runs})):
        arm_runs = sorted((r for r in runs if r["arm"] == arm), key=lambda r: r["seed"])
        for k, r in enumerate(arm_runs):
            ax.plot(r["steps"], r["mean_reward"], color=f"C{i}", lw=1, alpha=0.45,
                    label=f"{arm}: one line per seed ({len(arm_runs)} seeds)" if k == 0 else None)
        common = min(len(r["steps"]) for r in arm_runs)
        median = np.median([r["mean_reward"][:common] for r in arm_runs], axis=0)
        ax.plot(arm_runs[0]["steps"][:common], median, color=f"C{i}", lw=2.5, label=f"{arm}: median over seeds")
    finish_reward_curves(fig, ax, title, path, legend_size=7)


def _run_all(jobs: list[dict[str, Any]], workers: int, runs: list[dict[str, Any]], runs_file: Path) -> None:
    """Run the jobs, ``workers`` at a time, appending each finished run to ``runs`` and ``runs_file`` at once; a failed
    run does not stop the others (the failures are raised together at the end)."""
    failures = []
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        for future in as_completed([pool.submit(run_one, job) for job in jobs]):
            try:
                run = future.result()
            except Exception as error:  # noqa: BLE001 - reported with the others below
                failures.append(str(error))
                continue
            runs.append(run)
            with open(runs_file, "a", encoding="utf-8") as f:
                f.write(json.dumps(run) + "\n")
            print(f"{run['arm']} seed {run['seed']}: final {run['final']:.2f} at {run['final_step']} steps "
                  f"({run['seconds']:.0f}s)", flush=True)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    if failures:
        raise RuntimeError(f"{len(failures)} of {len(jobs)} runs failed:\n" + "\n".join(failures))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="a study's best trial against the zoo_configs entry, side by side")
    parser.add_argument("--algo", choices=("dec_ppo", "dec_airl"), required=True)
    parser.add_argument("--domain", choices=sorted(DOMAINS), required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--trial", type=int, default=None, help="trial number (default: the study's best)")
    parser.add_argument("--workers", type=int, default=1, help="runs at once (one core each)")
    parser.add_argument("--conf-file", default=None, help="the entry's YAML, for both arms (default: zoo_configs/ALGO.yml)")
    parser.add_argument("--entry-label", default="zoo_configs entry", help="the entry's arm in the results")
    parser.add_argument("--name", default=None, help="another comparison beside the default one (its own files)")
    parser.add_argument("--demos", default=None, help="DecAIRL demonstrations (default: the study's)")
    parser.add_argument("--output-dir", default=str(RESULTS))
    parser.add_argument("--log-folder", default="logs/zoo_entry_check")
    parser.add_argument("--report", action="store_true", help="run nothing; write the JSON and PNG from the runs")
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if not args.report and not zoo_loads_trials():
        raise RuntimeError("this rl-zoo3 cannot load a study's trial (train --trial-id is newer than 2.2.1); upgrade it")
    out = Path(args.output_dir)
    env_id = DOMAINS[args.domain]
    storage, study_name, study = _study(args.algo, args.domain, out)
    trial = chosen_trial(study, args.trial)
    # a study from before a budget key was kept ran with zoo_sweep.py's default for it
    defaults = sweep_args(["--algo", args.algo, "--domain", args.domain])
    attrs = {"n_timesteps": defaults.timesteps, "n_evaluations": defaults.n_evaluations,
             "eval_episodes": defaults.eval_episodes, **study.user_attrs}
    timesteps = int(attrs["n_timesteps"])
    conf_file = Path(args.conf_file) if args.conf_file else ROOT / "zoo_configs" / f"{args.algo}.yml"
    sha = entry_hash(conf_file, env_id)
    demos = None
    if args.algo == "dec_airl":
        demos = args.demos or attrs.get("demos") or os.path.relpath(out / f"zoo_sweep_{args.domain}_demos.npz")
        if not args.report and not Path(demos).exists():
            raise ValueError(f"no demonstrations file {demos} (the study's); pass --demos")
    stem = f"zoo_entry_check_{args.algo}_{args.domain}" + (f"_{args.name}" if args.name else "")
    runs_file = out / f"{stem}_runs.jsonl"
    runs = [json.loads(line) for line in runs_file.read_text().splitlines()] if runs_file.exists() else []
    arms = {args.entry_label: None, f"trial {trial.number}": trial.number}
    unknown = {r["arm"] for r in runs} - set(arms)
    if unknown:
        raise ValueError(f"{display_path(runs_file)} holds arms {sorted(unknown)}, not {sorted(arms)}: pass --name "
                         f"to start another comparison beside it, or the --entry-label / --trial it was run with")
    if not args.report:
        check_one_comparison(runs, sha, trial.number, timesteps, runs_file)
    log_folder = Path(args.log_folder)
    conf_copy = log_folder / f"entry_{sha[:12]}.yml"
    if not args.report:
        log_folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(conf_file, conf_copy)
    base = {"algo": args.algo, "env_id": env_id, "timesteps": timesteps, "n_evaluations": attrs["n_evaluations"],
            "eval_episodes": attrs["eval_episodes"], "storage": storage, "study_name": study_name, "demos": demos,
            "n_envs": attrs.get("sweep_n_envs"), "log_folder": str(log_folder), "conf_copy": str(conf_copy),
            "conf_shown": display_path(conf_file), "entry_sha256": sha}
    done = {(r["arm"], r["seed"]) for r in runs}
    jobs = [{**base, "arm": arm, "trial": number, "seed": seed}
            for seed in args.seeds for arm, number in arms.items() if (arm, seed) not in done]
    if not args.report and jobs:
        _run_all(jobs, args.workers, runs, runs_file)
    if not runs:
        raise ValueError(f"no runs in {display_path(runs_file)} (run without --report first)")
    summary = summarize(runs)
    title = (f"{args.algo} on {env_id}: {args.entry_label} vs study trial {trial.number}, {timesteps} env steps\n"
             f"mean reward of {attrs['eval_episodes']} deterministic evaluation episodes; "
             f"seeds {sorted({r['seed'] for r in runs})}")
    png = out / f"{stem}.png"
    plot(runs, title, png)
    result = {"algo": args.algo, "env_id": env_id, "study": study_name, "trial": trial.number,
              "trial_value_in_study": float(trial.value), "trial_params": trial.params,
              "entry": {"label": args.entry_label, "conf_files": sorted({r.get("conf_file", "?") for r in runs}),
                        "sha256": sorted({r.get("entry_sha256", "?") for r in runs})},
              "budget": {k: attrs[k] for k in ("n_timesteps", "n_evaluations", "eval_episodes")},
              "figure": "the last evaluation, at the end of the budget", "arms": summary,
              "files": {"runs": display_path(runs_file), "png": display_path(png)}}
    path = out / f"{stem}.json"
    tmp = path.with_name(path.stem + ".tmp.json")
    tmp.write_text(json.dumps(result, indent=2, default=str), encoding="utf-8")
    os.replace(tmp, path)
    for arm, s in summary.items():
        print(f"{arm}: median {s['median']:.2f}, worst {s['worst']:.2f} over seeds {s['seeds']}")
    return result


if __name__ == "__main__":
    main()
