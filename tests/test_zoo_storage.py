"""Sweeps across machines: two zoo `-optimize` workers share one Optuna study on a PostgreSQL server.

`.ci/run` starts a throwaway server (`.ci/postgres.sh`) and exports SB3_DECAIRL_TEST_POSTGRES_URL;
without it the test is skipped, so a developer without PostgreSQL still passes.
"""

import ast
import os
import pathlib
import re
import subprocess
import sys
import uuid

import pytest

pytest.importorskip("rl_zoo3")
optuna = pytest.importorskip("optuna")

URL_VARIABLE = "SB3_DECAIRL_TEST_POSTGRES_URL"
CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "zoo_configs"
FINISHED = re.compile(r"Trial (\d+) finished with value: (\S+) and parameters: (\{.*?\})\. Best is")
N_TRIALS = 2


def _worker(url: str, study: str, seed: int, log_dir: pathlib.Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sb3_decairl.zoo", "train", "--algo", "dec_ppo", "--env", "sb3_decairl/OnionSorting-v0",
           "--conf-file", str(CONFIGS / "dec_ppo.yml"), "-optimize", "--n-trials", str(N_TRIALS), "-n", "128",
           "--eval-episodes", "1", "--pruner", "none", "--sampler", "random", "--no-optim-plots", "--num-threads", "1",
           "--storage", url, "--study-name", study, "--seed", str(seed), "-f", str(log_dir), "-params", "n_envs:2",
           "--search-space", "n_steps:[16]", "batch_size:[32]", "n_epochs:[1]", "net_arch:['64']"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)


def test_two_workers_share_one_study_on_postgresql(tmp_path):
    url = os.environ.get(URL_VARIABLE)
    if not url:
        pytest.skip(f"{URL_VARIABLE} is not set (.ci/run starts a PostgreSQL server and sets it)")
    pytest.importorskip("psycopg")
    study_name = f"two_workers_{uuid.uuid4().hex[:8]}"
    # create the study (and the schema) once, as on a real cluster, before the workers start
    optuna.create_study(storage=url, study_name=study_name, direction="maximize")
    try:
        workers = [_worker(url, study_name, seed, tmp_path / f"worker{seed}") for seed in (1, 2)]
        logs = [w.communicate(timeout=240)[0] for w in workers]
        for worker, log in zip(workers, logs):
            assert worker.returncode == 0, log[-3000:]
        reported = [{int(n): (float(v), ast.literal_eval(p)) for n, v, p in FINISHED.findall(log)} for log in logs]
        assert [len(r) for r in reported] == [N_TRIALS, N_TRIALS], logs
        assert not set(reported[0]) & set(reported[1]), "the workers ran distinct trials"

        study = optuna.load_study(study_name=study_name, storage=url)
        trials = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
        assert len(trials) == 2 * N_TRIALS == len(study.trials)
        by_number = {t.number: t for t in trials}
        for worker_trials in reported:
            for number, (value, params) in worker_trials.items():
                stored = by_number[number]
                assert stored.params == params and stored.value == pytest.approx(value)
                assert {"learning_rate", "n_steps", "batch_size", "gamma", "net_arch"} <= set(stored.params)
    finally:
        optuna.delete_study(study_name=study_name, storage=url)
