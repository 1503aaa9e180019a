"""What the JSON member of each model file the package writes may hold: one schema per file format, checked when the
member is read, before anything is built from it.

:func:`~sb3_decairl.persistence.archive.read_json_member` (hence every trainer's ``load`` through
:func:`~sb3_decairl.persistence.archive.read_model_file`, and ``LocalPolicy.load``) calls :func:`check_model_config`
on each settings object whose ``format`` names one of :data:`SCHEMAS` (which format each algorithm writes, and
with which schema, is the algorithm registry's, :mod:`sb3_decairl.registry`, which registers them here with
:func:`register_schema`: this package imports no algorithm). Every field gets its type and range checked
(``num_timesteps`` an int >= 0, ``bc_done`` a real bool, a learning rate a finite number >= 0, a seed an int or
null, hidden sizes lists of positive ints, activations and ``gen_reward`` from the short lists the package
writes, classes only from the table of :func:`~sb3_decairl.persistence.classes.allowed_class_names`), and top-level
keys the format never holds are refused. A failure is a ``ValueError`` naming the file, the member and the field::

    'm.zip': member 'dec_airl.json': field 'generator.counters.num_timesteps' must be an int >= 0, got -1000

Fields that files of earlier versions lack and the loaders default (``config.get("x", default)``) are optional.
Parts that a reader of their own already checks field by field (the agent layout: ``AgentLayout.from_dict``; the
random states: numpy's and Python's ``setstate``) are only required to have the right shape here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sb3_decairl.persistence.bounds import (check_co_gail_learning_rate, check_env_copies, check_generator_sizes,
                                            check_local_policy_sizes, check_reward_net_sizes, check_rollout_size)
from sb3_decairl.persistence.records import DEC_PPO, LOCAL_POLICY
from sb3_decairl.persistence.specs import Record, _Invalid

#: a file format's schema: the member's record and the checks across fields run after it
FileSchema = tuple[Record, tuple[Callable[[dict[str, Any]], None], ...]]

_GENERATOR_ROLLOUT = check_rollout_size("generator")
_GENERATOR_SIZES = check_generator_sizes("generator", "layout")
#: the checks across fields of each trainer's format (sizes against :mod:`sb3_decairl.common.limits`). The whole schemas
#: of the trainers with a config, record and checks, are made above this floor, where the configs are:
#: ``sb3_decairl.configs.DEC_AIRL_FILE`` (the record of :data:`~sb3_decairl.persistence.records.DEC_AIRL_FIELDS`
#: with ``DecAIRLConfig``'s settings, and :data:`DEC_AIRL_CHECKS`), ``DEC_GAIL_FILE``, ``BC_FILE``, ``CO_GAIL_FILE``
#: and ``SUPERSUIT_PPO_FILE``; :mod:`sb3_decairl.registry` registers each (:func:`register_schema`)
DEC_AIRL_CHECKS = (_GENERATOR_ROLLOUT, _GENERATOR_SIZES,
                   check_reward_net_sizes("reward_net", "layout", ("hid_sizes", "potential_hid_sizes")))
DEC_GAIL_CHECKS = (_GENERATOR_ROLLOUT, _GENERATOR_SIZES, check_reward_net_sizes("reward_net", "layout", ("hid_sizes",)))
BC_CHECKS = (_GENERATOR_ROLLOUT, _GENERATOR_SIZES)
CO_GAIL_CHECKS = (_GENERATOR_ROLLOUT, check_co_gail_learning_rate, check_generator_sizes("generator", "latent.layout"),
                  check_reward_net_sizes("discriminator", "latent.layout", ("hid_sizes",), code_field="latent.code_size"))
SUPERSUIT_PPO_CHECKS = (check_rollout_size("ppo"), check_env_copies, check_generator_sizes("ppo", "layout"),
                        check_reward_net_sizes("reward_hid_sizes", "layout", ()))
#: DecPPO's file (no trainer settings: its generator's hyperparameters are checked by ``generator_spec``)
DEC_PPO_FILE: FileSchema = (DEC_PPO, (_GENERATOR_ROLLOUT, check_generator_sizes(
    "generator", "generator.hyperparameters.policy_kwargs.agent_layout.__agent_layout__")))
LOCAL_POLICY_FILE: FileSchema = (LOCAL_POLICY, (check_local_policy_sizes,))

#: format -> its schema: LocalPolicy's (not an algorithm's: it is here from the start) and the trainers' formats,
#: which :mod:`sb3_decairl.registry` registers from its table when the package is imported (a view of the registry;
#: change the registry, not this dict)
SCHEMAS: dict[str, FileSchema] = {"sb3_decairl.LocalPolicy/2": LOCAL_POLICY_FILE}


def register_schema(file_format: str, schema: FileSchema) -> None:
    """Check files of ``file_format`` against ``schema`` from now on (idempotent; the registry's entries that share a
    format share its schema).

    :param file_format: the ``format`` the file's JSON member names (``"sb3_decairl.DecAIRL/2"``)
    :param schema: its record and cross-field checks
    :raises ValueError: when the format already has another schema
    """
    known = SCHEMAS.get(file_format)
    if known is not None and known is not schema:
        raise ValueError(f"the file format {file_format!r} already has another schema")
    SCHEMAS[file_format] = schema


def check_model_config(config: Any, path: str, member: str) -> None:
    """Refuse a settings object that breaks its format's schema (see the module docstring); settings of a format
    without a schema (an earlier format, another class's file) are left to the caller, which refuses or reads them.

    :param config: the parsed JSON member
    :param path: the file, for the messages
    :param member: the member, for the messages
    :raises ValueError: naming ``path``, ``member`` and the field
    """
    if not isinstance(config, dict):
        return
    fmt = config.get("format")
    schema = SCHEMAS.get(fmt) if isinstance(fmt, str) else None
    if schema is None:
        return
    record, cross_checks = schema
    unknown = sorted(str(key) for key in config if key not in record.required and key not in record.optional)
    if unknown:
        raise ValueError(f"{path!r}: member {member!r}: top-level key(s) {unknown} are not fields of a {fmt} file "
                         "(a file this package writes never holds them); refused")
    try:
        record.check(config, "")
        for check in cross_checks:
            check(config)
    except _Invalid as invalid:
        raise ValueError(f"{path!r}: member {member!r}: field {invalid.field!r} {invalid.message}") from None
