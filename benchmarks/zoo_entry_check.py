"""Is a study's best trial better than the ``zoo_configs/`` entry? Both trained side by side, several seeds.

An Optuna study (``zoo_sweep.py``) ranks each setting by one seed; before a trial's settings replace a
``zoo_configs/`` entry they are checked here on fresh seeds. For each seed, the zoo trains the entry as it is
(``python -m sb3_decairl.zoo train --algo ALGO --env ENV --conf-file zoo_configs/ALGO.yml``) and the entry with the
trial's parameters on top (the same command with ``--storage/--study-name/--trial-id``, as a user would load it),
for the study's own budget, and evaluates each with the zoo's evaluation callback (mean reward of
``--eval-episodes`` deterministic episodes every ``timesteps / n_evaluations`` env steps, masks on the onion line).
The figure compared is the **last** evaluation, at the end of the budget (no best-moment selection): median and worst
seed per arm.

    python benchmarks/zoo_entry_check.py --algo dec_ppo --domain feeding --seeds 1 2 3 --workers 2

Each run keeps the hyperparameters the zoo trained it with (its saved ``config.yml``, read without building any Python
object), so the results say what the entry was when it was checked. Each finished (arm, seed) run is appended to ``results/zoo_entry_check_<algo>_<domain>_runs.jsonl`` and skipped on
restart; ``--report`` writes ``zoo_entry_check_<algo>_<domain>.json`` / ``.png`` from that file. The zoo's logs and
models go to ``--log-folder`` (not committed).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from figures import finish_reward_curves  # noqa: E402
from repo_paths import ROOT, display_path  # noqa: E402
from zoo_sweep import DOMAINS, RESULTS  # noqa: E402


def _study(algo: str, domain: str, results: Path) -> tuple[str, str, Any]:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{os.path.relpath(results / f'zoo_sweep_{algo}_{domain}.db')}"
    name = f"{algo}_{domain}"
    return storage, name, optuna.load_study(study_name=name, storage=storage)


def best_trial(study: Any) -> Any:
    """The complete trial with the highest finite value."""
    complete = [t for t in study.trials if t.state.name == "COMPLETE" and t.value is not None and np.isfinite(t.value)]
    if not complete:
        raise ValueError(f"study {study.study_name!r} has no complete trial")
    return max(complete, key=lambda t: t.value)


def zoo_loads_trials() -> bool:
    """Whether the installed rl-zoo3's ``train`` takes ``--trial-id`` (added after 2.2.1)."""
    import inspect

    from rl_zoo3.exp_manager import ExperimentManager

    return "trial_id" in inspect.signature(ExperimentManager.__init__).parameters


class _ZooConfigLoader(yaml.SafeLoader):
    """Reads the ``config.yml`` the zoo saves beside a run without building any Python object: its
    ``collections.OrderedDict`` becomes a dict, a ``!!python/name:`` tag (an activation class) its dotted name."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    return {key: value for key, value in loader.construct_sequence(node.value[0], deep=True)}


def _python_tag(loader: yaml.SafeLoader, suffix: str, node: yaml.Node) -> str:
    return suffix.removeprefix("name:")


_ZooConfigLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
_ZooConfigLoader.add_multi_constructor("tag:yaml.org,2002:python/", _python_tag)


def used_hyperparams(log: Path) -> dict[str, Any] | None:
    """The hyperparameters the zoo trained a run with (its saved ``config.yml`` under ``log``), or ``None``."""
    found = sorted(Path(log).rglob("config.yml"))
    if not found:
        return None
    return yaml.load(found[-1].read_text(encoding="utf-8"), Loader=_ZooConfigLoader)


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Train one arm for one seed with the zoo in a subprocess; return its evaluations."""
    log = Path(job["log_folder"]) / f"{job['arm']}_seed{job['seed']}"
    cmd = [sys.executable, "-m", "sb3_decairl.zoo", "train", "--algo", job["algo"], "--env", job["env_id"],
           "--conf-file", job["conf_file"], "-n", str(job["timesteps"]),
           "--eval-freq", str(job["timesteps"] // job["n_evaluations"]), "--eval-episodes", str(job["eval_episodes"]),
           "--seed", str(job["seed"]), "-f", str(log), "--num-threads", "1", "--verbose", "0"]
    if job["trial"] is not None:
        cmd += ["--storage", job["storage"], "--study-name", job["study_name"], "--trial-id", str(job["trial"])]
    if job["demos"]:
        cmd += ["-params", f"demos:{job['demos']!r}"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=os.getcwd(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{job['arm']} seed {job['seed']} failed:\n{proc.stderr[-3000:]}")
    found = sorted(log.rglob("evaluations.npz"), key=lambda p: p.stat().st_mtime)
    if not found:
        raise RuntimeError(f"{job['arm']} seed {job['seed']}: no evaluations.npz under {log}")
    with np.load(found[-1], allow_pickle=False) as data:
        steps, results = data["timesteps"].tolist(), data["results"].mean(axis=1).tolist()
    return {"arm": job["arm"], "trial": job["trial"], "seed": job["seed"], "timesteps": job["timesteps"],
            "conf_file": display_path(job["conf_file"]),
            "steps": steps, "mean_reward": results, "final": results[-1], "final_step": steps[-1],
            "seconds": time.perf_counter() - start, "hyperparams": used_hyperparams(log)}


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Median and worst final reward per arm, over its seeds."""
    out: dict[str, Any] = {}
    for arm in sorted({r["arm"] for r in runs}):
        finals = [r["final"] for r in runs if r["arm"] == arm]
        seeds = [r["seed"] for r in runs if r["arm"] == arm]
        used = [r.get("hyperparams") for r in runs if r["arm"] == arm]
        out[arm] = {"seeds": seeds, "final_mean_reward": finals, "median": float(np.median(finals)),
                    "worst": float(np.min(finals)), "best": float(np.max(finals)),
                    "hyperparams": used[0] if all(u == used[0] for u in used) else used}
    return out


def plot(runs: list[dict[str, Any]], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for i, arm in enumerate(sorted({r["arm"] for r in runs})):
        arm_runs = [r for r in runs if r["arm"] == arm]
        for k, r in enumerate(arm_runs):
            ax.plot(r["steps"], r["mean_reward"], color=f"C{i}", lw=1, alpha=0.45,
                    label=f"{arm}: one line per seed ({len(arm_runs)} seeds)" if k == 0 else None)
        common = min(len(r["steps"]) for r in arm_runs)
        median = np.median([r["mean_reward"][:common] for r in arm_runs], axis=0)
        ax.plot(arm_runs[0]["steps"][:common], median, color=f"C{i}", lw=2.5, label=f"{arm}: median over seeds")
    finish_reward_curves(fig, ax, title, path, legend_size=7)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="a study's best trial against the zoo_configs entry, side by side")
    parser.add_argument("--algo", choices=("dec_ppo", "dec_airl"), required=True)
    parser.add_argument("--domain", choices=sorted(DOMAINS), required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--trial", type=int, default=None, help="trial number (default: the study's best)")
    parser.add_argument("--workers", type=int, default=1, help="runs at once (one core each)")
    parser.add_argument("--conf-file", default=None,
                        help="the entry's YAML for both arms (default: zoo_configs/ALGO.yml; a copy keeps a run's entry "
                             "fixed while the file in the repository changes)")
    parser.add_argument("--demos", default=None, help="DecAIRL demonstrations (default: the study's)")
    parser.add_argument("--output-dir", default=str(RESULTS))
    parser.add_argument("--log-folder", default="logs/zoo_entry_check")
    parser.add_argument("--report", action="store_true", help="run nothing; write the JSON and PNG from the runs")
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if not args.report and not zoo_loads_trials():
        raise RuntimeError("this rl-zoo3 cannot load a study's trial (train --trial-id came after 2.2.1); upgrade it")
    out = Path(args.output_dir)
    storage, study_name, study = _study(args.algo, args.domain, out)
    trial = best_trial(study) if args.trial is None else study.trials[args.trial]
    if trial.number == 0:
        raise ValueError("rl-zoo3's train skips --trial-id 0 (it tests the id for truth); trial 0 cannot be loaded")
    attrs = study.user_attrs
    demos = None
    if args.algo == "dec_airl":
        demos = args.demos or os.path.relpath(out / f"zoo_sweep_{args.domain}_demos.npz")
    stem = f"zoo_entry_check_{args.algo}_{args.domain}"
    runs_file = out / f"{stem}_runs.jsonl"
    runs = [json.loads(line) for line in runs_file.read_text().splitlines()] if runs_file.exists() else []
    base = {"algo": args.algo, "env_id": DOMAINS[args.domain], "timesteps": attrs["n_timesteps"],
            "n_evaluations": attrs["n_evaluations"], "eval_episodes": attrs["eval_episodes"], "storage": storage,
            "study_name": study_name, "demos": demos, "log_folder": args.log_folder,
            "conf_file": str(Path(args.conf_file) if args.conf_file else ROOT / "zoo_configs" / f"{args.algo}.yml")}
    arms = {"zoo_configs entry": None, f"trial {trial.number}": trial.number}
    done = {(r["arm"], r["seed"]) for r in runs}
    jobs = [{**base, "arm": arm, "trial": number, "seed": seed}
            for seed in args.seeds for arm, number in arms.items() if (arm, seed) not in done]
    if not args.report and jobs:
        with ThreadPoolExecutor(max_workers=args.workers) as pool:
            for future in as_completed([pool.submit(run_one, job) for job in jobs]):
                run = future.result()
                runs.append(run)
                with open(runs_file, "a", encoding="utf-8") as f:
                    f.write(json.dumps(run) + "\n")
                print(f"{run['arm']} seed {run['seed']}: final {run['final']:.2f} at {run['final_step']} steps "
                      f"({run['seconds']:.0f}s)", flush=True)
    missing = [run for run in runs if run.get("hyperparams") is None]
    for run in missing:  # runs written before the hyperparameters were kept: read them from the zoo's log, if still there
        run["hyperparams"] = used_hyperparams(Path(args.log_folder) / f"{run['arm']}_seed{run['seed']}")
    if any(run["hyperparams"] is not None for run in missing):
        tmp = runs_file.with_name(runs_file.name + ".tmp")
        tmp.write_text("".join(json.dumps(run) + "\n" for run in runs), encoding="utf-8")
        os.replace(tmp, runs_file)
    if not runs:
        raise ValueError(f"no runs in {display_path(runs_file)} (run without --report first)")
    summary = summarize(runs)
    title = (f"{args.algo} on {DOMAINS[args.domain]}: zoo_configs entry vs study trial {trial.number}, "
             f"{attrs['n_timesteps']} env steps\nmean reward of {attrs['eval_episodes']} deterministic evaluation "
             f"episodes; seeds {sorted({r['seed'] for r in runs})}")
    png = out / f"{stem}.png"
    plot(runs, title, png)
    result = {"algo": args.algo, "env_id": DOMAINS[args.domain], "study": study_name, "trial": trial.number,
              "trial_value_in_study": float(trial.value), "trial_params": trial.params,
              "budget": {k: attrs[k] for k in ("n_timesteps", "n_evaluations", "eval_episodes")},
              "figure": "the last evaluation, at the end of the budget", "arms": summary,
              "files": {"runs": display_path(runs_file), "png": display_path(png)}}
    path = out / f"{stem}.json"
    path.write_text(json.dumps(result, indent=2, default=str))
    for arm, s in summary.items():
        print(f"{arm}: median {s['median']:.2f}, worst {s['worst']:.2f} over seeds {s['seeds']}")
    return result


if __name__ == "__main__":
    main()
