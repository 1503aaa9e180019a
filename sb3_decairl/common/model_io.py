"""Earlier home of :mod:`sb3_decairl.persistence.archive` (and ``classes``, ``values``): importing it still works for
a release, with a ``DeprecationWarning`` naming the new path (:func:`sb3_decairl.common.deprecation.moved_module`).
"""

from sb3_decairl.common.deprecation import moved_module

moved_module(globals(), also=("sb3_decairl.persistence.classes", "sb3_decairl.persistence.values"))
