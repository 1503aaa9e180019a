"""Earlier home of :mod:`sb3_decairl.persistence.schema` (and ``specs``, ``records``, ``bounds``, ``tensors``; the
trainers' file schemas, ``DEC_AIRL_FILE`` and the others, are built from their typed configs in
:mod:`sb3_decairl.configs` now): importing it still works for a release, with a ``DeprecationWarning`` naming the new
path (:func:`sb3_decairl.common.deprecation.moved_module`).
"""

from sb3_decairl.common.deprecation import moved_module

#: the trainers' formats whose schema and record this module held: ``<NAME>_FILE`` and its record ``<NAME>``
_TRAINER_FORMATS = ("BC", "CO_GAIL", "DEC_AIRL", "DEC_GAIL", "SUPERSUIT_PPO")

moved_module(globals(), extra={f"{name}_FILE": f"sb3_decairl.configs:{name}_FILE" for name in _TRAINER_FORMATS},
             also=tuple(f"sb3_decairl.persistence.{m}" for m in ("specs", "records", "bounds", "tensors")))
globals().update({name: globals()[f"{name}_FILE"][0] for name in _TRAINER_FORMATS})  # each schema's record
globals()["__all__"] += list(_TRAINER_FORMATS)  # the list moved_module made
