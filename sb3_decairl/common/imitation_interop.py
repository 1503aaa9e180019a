"""Earlier home of :mod:`sb3_decairl.interop.imitation`; importing a name from here still works, with a warning."""

from __future__ import annotations

import warnings
from typing import Any


def __getattr__(name: str) -> Any:
    # Resolved on first use, so this module imports nothing above ``common`` (docs/design.md, 3).
    import sb3_decairl.interop.imitation as moved

    if name.startswith("__"):
        raise AttributeError(name)
    warnings.warn(
        "sb3_decairl.common.imitation_interop moved to sb3_decairl.interop.imitation; import from there",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(moved, name)
