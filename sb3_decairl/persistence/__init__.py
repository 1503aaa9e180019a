"""The package's model files: one format for every trainer, ``LocalPolicy`` and ``DecPPO`` (a zip of a JSON member
and tensor members, read and written without pickles), one module per job:

- :mod:`~sb3_decairl.persistence.archive`: the zip, read and written (paths, members, size limits, errors);
- :mod:`~sb3_decairl.persistence.reading`: regular files only, zip directories and ``.npz`` archives checked first;
- :mod:`~sb3_decairl.persistence.classes`: the class table, the only classes a file may name;
- :mod:`~sb3_decairl.persistence.values`: hyperparameters, spaces and schedules as JSON;
- :mod:`~sb3_decairl.persistence.specs`, :mod:`~sb3_decairl.persistence.records`: the schemas' field types, and the
  record of each format; :mod:`~sb3_decairl.persistence.bounds`: the checks across fields (sizes);
- :mod:`~sb3_decairl.persistence.schema`: format -> schema, checked on every read;
  :mod:`~sb3_decairl.persistence.tensors`: the checks of the tensor members.

It imports ``common/`` and no algorithm: :mod:`sb3_decairl.registry` hands it each format's schema and the source of
the algorithms' classes (tests/test_package_layout.py).
"""
