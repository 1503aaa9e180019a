"""Earlier home of :mod:`sb3_decairl.persistence.schema` (and ``specs``, ``records``, ``bounds``, ``tensors``):
importing it still works for a release, with a ``DeprecationWarning`` naming the new path
(:func:`sb3_decairl.common.deprecation.moved_module`).
"""

from sb3_decairl.common.deprecation import moved_module

moved_module(globals(), also=tuple(f"sb3_decairl.persistence.{m}" for m in ("specs", "records", "bounds", "tensors")))
