"""Random states as JSON, so that a trainer's file restores them without unpickling (docs/design.md, "File formats").

A seeded trainer saves its demo-sampling generator and numpy's and Python's global generators beside torch's (a
tensor in its ``.pth`` member); loading them back makes a resumed run bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch as th


def json_ready(value: Any) -> Any:
    """Tuples as lists, recursively (a generator's state as JSON)."""
    if isinstance(value, (tuple, list)):
        return [json_ready(v) for v in value]
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    return value


def numpy_state_to_json(state: tuple[Any, ...]) -> list[Any]:
    """numpy's legacy global state (``np.random.get_state()``) as JSON."""
    name, keys, pos, has_gauss, cached = state
    return [name, np.asarray(keys).tolist(), int(pos), int(has_gauss), float(cached)]


def numpy_state_from_json(data: list[Any]) -> tuple[Any, ...]:
    """The state :func:`numpy_state_to_json` wrote."""
    name, keys, pos, has_gauss, cached = data
    return (str(name), np.asarray(keys, dtype=np.uint32), int(pos), int(has_gauss), float(cached))


def python_state_from_json(data: list[Any]) -> tuple[Any, ...]:
    """Python's ``random.getstate()`` from its JSON form."""
    version, internal, gauss = data
    return (int(version), tuple(int(v) for v in internal), gauss)


def random_states_to_json(sampling: np.random.Generator) -> dict[str, Any]:
    """The states a trainer's file keeps: its own demo-sampling generator, numpy's and Python's global ones."""
    return {
        "demo_sampling": json_ready(sampling.bit_generator.state),
        "numpy_global": numpy_state_to_json(np.random.get_state()),
        "python_global": json_ready(random.getstate()),
    }


def restore_random_states(
    sampling: np.random.Generator, states: dict[str, Any], torch_state: th.Tensor, seeded: bool
) -> None:
    """Set the generators :func:`random_states_to_json` (and torch's state, saved as a tensor) describe.

    :param sampling: the trainer's demo-sampling generator (always restored)
    :param states: the JSON of :func:`random_states_to_json`
    :param torch_state: ``th.get_rng_state()`` at saving
    :param seeded: whether the trainer is seeded; only then are the global generators set (an unseeded run does not
        reach into the process's random streams)
    """
    sampling.bit_generator.state = states["demo_sampling"]
    if seeded:
        th.set_rng_state(torch_state)
        np.random.set_state(numpy_state_from_json(states["numpy_global"]))
        random.setstate(python_state_from_json(states["python_global"]))
