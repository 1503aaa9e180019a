"""Earlier home of :mod:`sb3_decairl.demos`: importing it still works for a release, with a ``DeprecationWarning``
naming the new path (:func:`sb3_decairl.common.deprecation.moved_module`). The file format's constants it gave live
in :mod:`sb3_decairl.demos.arrays`. Imported only by earlier user code: the package itself imports
:mod:`sb3_decairl.demos`.
"""

from sb3_decairl.common.deprecation import moved_module

moved_module(
    globals(),
    extra={
        "BOX_BOUND_RTOL": "sb3_decairl.demos.arrays:BOX_BOUND_RTOL",
        "FORMAT_NAME": "sb3_decairl.demos.arrays:FORMAT_NAME",
        "FORMAT_VERSION": "sb3_decairl.demos.arrays:FORMAT_VERSION",
    },
)
