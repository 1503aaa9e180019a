"""Checks of the committed results alone: what ``benchmarks/results/`` says agrees with the claims made from it.

Run from the repository's root::

    python -m benchmarks.check_results

Each check prints ``ok``, ``FAIL`` (with the failed assertion) or ``skip`` (a missing optional dependency) and its
name; the exit status is 1 when one failed. These checks read files only (no training, a few seconds in all): they
left the unit suite, which tests the code, because a result is data that changes when it is rerun, not when the code
does. ``.ci/run`` runs them.
"""

from __future__ import annotations

import json
import sys
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.repo_paths import ROOT

RESULTS = ROOT / "benchmarks" / "results"

CHECKS: list[Callable[[], None]] = []


class Skip(Exception):
    """A check that cannot run here (an optional dependency is missing)."""


def check(fn: Callable[[], None]) -> Callable[[], None]:
    """Register ``fn`` as a check (its docstring says what it checks)."""
    CHECKS.append(fn)
    return fn


def _json(name: str) -> Any:
    return json.loads((RESULTS / name).read_text())


def _study(name: str, db: str) -> Any:
    try:
        import optuna
    except ImportError as err:
        raise Skip("optuna is not installed") from err
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.load_study(study_name=name, storage=f"sqlite:///{RESULTS / db}")


@check
def every_json_result_parses() -> None:
    """Every ``.json`` of ``benchmarks/results/`` is valid JSON (each ``.jsonl`` line too)."""
    for path in sorted(RESULTS.rglob("*.json")):
        json.loads(path.read_text())
    for path in sorted(RESULTS.rglob("*.jsonl")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if line.strip():
                try:
                    json.loads(line)
                except ValueError as err:
                    raise AssertionError(f"{path.name} line {number}: {err}") from err


@check
def dec_ppo_feeding_trial_beat_the_old_entry_side_by_side() -> None:
    """The dec_ppo feeding study's best trial (>= 20 trials) is the one ``zoo_entry_check`` compared, and on the same
    fresh seeds (>= 3) its median and its worst seed are above the old ``zoo_configs`` entry's (the check that put the
    trial into ``zoo_configs/dec_ppo.yml``; that the YAML is the trial: ``tests/envs/test_feeding_training.py``)."""
    study = _study("dec_ppo_feeding", "zoo_sweep_dec_ppo_feeding.db")
    result = _json("zoo_entry_check_dec_ppo_feeding.json")
    best = max((t for t in study.trials if t.state.name == "COMPLETE"), key=lambda t: t.value)
    assert result["trial"] == best.number and len(study.trials) >= 20, (result["trial"], best.number)
    chosen, old = result["arms"][f"trial {best.number}"], result["arms"]["zoo_configs entry"]
    assert len(chosen["seeds"]) >= 3 and chosen["seeds"] == old["seeds"], (chosen["seeds"], old["seeds"])
    assert chosen["median"] > old["median"] and chosen["worst"] > old["worst"], (chosen, old)


@check
def dec_airl_feeding_entry_kept_over_the_studys_best_trial_deployed() -> None:
    """The dec_airl feeding study's best trial beat the entry only at the study's 200k steps; in the paper's
    deployment condition (the 0.1 offset) the entry at its own budget has the better median and worst seed, over the
    trial at 200k steps and over the trial given the entry's whole budget, so the entry stays the package's feeding
    run."""
    study = _study("dec_airl_feeding", "zoo_sweep_dec_airl_feeding.db")
    finished = [t for t in study.trials if t.state.name in ("COMPLETE", "PRUNED")]
    best = max((t for t in finished if t.state.name == "COMPLETE"), key=lambda t: t.value)
    result = _json("zoo_entry_check_dec_airl_feeding.json")
    assert len(finished) >= 20 and result["trial"] == best.number, (len(finished), result["trial"], best.number)
    trial_arm, entry_arm = result["arms"][f"trial {best.number}"], result["arms"]["zoo_configs entry"]
    assert trial_arm["seeds"] == entry_arm["seeds"] and len(trial_arm["seeds"]) >= 3
    assert trial_arm["median"] > entry_arm["median"]  # at 200k steps the trial wins ...

    def deployed(name: str, runs: list[str]) -> list[float]:
        table = _json(name)
        return [table[run]["offset_0.1"]["mean_reward"] for run in runs]

    trial_deployed = deployed("zoo_entry_check_dec_airl_feeding_deployed_trial19.json",
                              [f"trial{best.number}_s{s}" for s in trial_arm["seeds"]])
    entry_deployed = deployed("feeding_deployed_seeds.json", ["dec_airl_seed0", "dec_airl_seed1_public_path"])
    trial_at_entry_budget = deployed("zoo_entry_check_dec_airl_feeding_deployed_trial19_746k.json",
                                     [f"trial{best.number}_746k_s{s}" for s in trial_arm["seeds"][:2]])
    for trial_figures in (trial_deployed, trial_at_entry_budget):  # ... deployed, the entry wins
        assert np.median(entry_deployed) > np.median(trial_figures), (entry_deployed, trial_figures)
        assert min(entry_deployed) > min(trial_figures), (entry_deployed, trial_figures)


def main(argv: list[str] | None = None) -> int:
    del argv
    failed = 0
    for fn in CHECKS:
        try:
            fn()
        except Skip as why:
            print(f"skip  {fn.__name__} ({why})")
        except Exception:  # an assertion, a missing file or key: the check failed
            failed += 1
            print(f"FAIL  {fn.__name__}\n{traceback.format_exc(limit=2)}")
        else:
            print(f"ok    {fn.__name__}")
    print(f"{len(CHECKS) - failed}/{len(CHECKS)} result checks passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
