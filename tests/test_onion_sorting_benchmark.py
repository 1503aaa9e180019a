"""benchmarks/onion_sorting.py: what its results keep of the command line."""

from __future__ import annotations

import argparse
import pathlib

from benchmarks import onion_sorting as sweep


def test_the_results_keep_the_runs_file_without_this_machines_paths(tmp_path):
    inside = sweep.RESULTS / "onion_sorting_runs.jsonl"
    settings = sweep._settings(argparse.Namespace(runs_file=str(inside), seeds=10))
    assert settings == {"runs_file": "benchmarks/results/onion_sorting_runs.jsonl", "seeds": 10}
    outside = tmp_path / "elsewhere" / "my_runs.jsonl"
    assert sweep._settings(argparse.Namespace(runs_file=str(outside)))["runs_file"] == "my_runs.jsonl"
    assert not pathlib.Path(settings["runs_file"]).is_absolute()
