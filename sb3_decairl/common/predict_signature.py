"""What a policy's ``predict`` accepts, read from its signature (so a caller passes action masks only where taken)."""

from __future__ import annotations

import inspect
from typing import Any


def accepts_action_masks(policy: Any) -> bool:
    """Whether ``policy.predict`` takes an ``action_masks`` argument."""
    try:
        params = inspect.signature(policy.predict).parameters
    except (TypeError, ValueError):
        return False
    return "action_masks" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
