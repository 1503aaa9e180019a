"""The benchmark scripts: every number of ``docs/benchmarks.md`` and ``benchmarks/results/`` is rerun by one of them.

A package so that the scripts import each other by name (``from benchmarks.feeding import deployed_team``); it is
not part of the installed ``sb3_decairl`` wheel. Run a script from the repository's root as a module::

    python -m benchmarks.onion_end_of_budget --seeds 10
"""
