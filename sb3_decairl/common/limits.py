"""The upper bounds of every size that decides how much memory a model file (or a trainer's argument) makes the package
allocate: environments, rollouts, batches, observation and action widths, agents, layers and their weights, members of
a zip.

A size read from a file is compared with its bound before anything is built from it (the schemas of
:mod:`sb3_decairl.persistence.schema`, the zip checks of :mod:`sb3_decairl.persistence.archive`, ``AgentLayout.from_dict``),
so a hand-edited ``n_envs = 10**9`` or ``net_arch = [16384, 16384]`` is a ``ValueError`` naming the file and the field,
never a ``MemoryError``, a ``RuntimeError`` from torch's allocator or a hang. The bounds are far above what the
package's trainers and recipes use (the rollouts of ``zoo_configs/`` are at most 32 x 512 steps, the nets 64 to 256
wide on observations of at most a few hundred numbers) and below what one machine holds.
"""

from __future__ import annotations

from collections.abc import Sequence

#: agents of one team (one actor each)
MAX_AGENTS = 1024
#: env copies one generator (or SuperSuitPPO) steps: each copy is an env object in this process (the command line's
#: ``--n-envs`` has the same bound)
MAX_ENVS = 1024
#: a generator's env entries: its env copies, or for SuperSuitPPO's PPO one entry per agent of each copy
MAX_ENV_ENTRIES = MAX_ENVS * MAX_AGENTS
#: steps per env entry in one rollout (PPO's ``n_steps``)
MAX_N_STEPS = 2**20
#: transitions in one rollout, ``n_envs * n_steps``: the rollout buffer holds this many rows
MAX_ROLLOUT_STEPS = 2**22
#: numbers the rollout buffer holds, ``n_envs * n_steps * (observation width + action width)``: 2**28 float32 are 1 GiB
MAX_ROLLOUT_VALUES = 2**28
#: rows of one minibatch: PPO's ``batch_size``, the discriminator's ``demo_batch_size``, the ``bc_batch_size`` of
#: behaviour cloning (no batch is larger than a rollout of :data:`MAX_ROLLOUT_STEPS`)
MAX_BATCH_SIZE = MAX_ROLLOUT_STEPS
#: width of an observation (a flattened ``Box``, an agent's or the global one, a LocalPolicy's ``input_dim``)
MAX_OBS_DIM = 2**20
#: width of an action: a ``Discrete`` agent's number of actions, a ``MultiDiscrete``'s actions together, a ``Box``
#: action's numbers (the action heads and the reward nets' one-hot inputs are this wide)
MAX_ACTIONS = 2**20
#: dimensions of a ``Box`` space's shape
MAX_SPACE_DIMS = 8
#: the widest hidden layer a file may describe (the package's nets are 64 to 256 wide)
MAX_HIDDEN_SIZE = 16384
#: hidden layers of one net (the package's have 2)
MAX_HIDDEN_LAYERS = 64
#: weights and biases of one net a file describes (a policy's actors and critic together, a reward net's parts
#: together, a LocalPolicy, a discriminator): 2**26 float32 are 256 MiB, and Adam keeps two more copies. The
#: package's nets hold 10**4 to 10**5
MAX_NET_PARAMETERS = 2**26
#: members of a model zip (the package writes 2 or 3); the zip's directory is checked before and as it is read
MAX_ZIP_MEMBERS = 256
#: the most one member of a model zip may expand to: this many bytes plus :data:`MAX_MEMBER_RATIO` times its
#: compressed size (checked against the zip's directory before the member is read: no zip bombs)
MAX_MEMBER_BASE = 64 * 2**20
MAX_MEMBER_RATIO = 200
#: passes over a batch or a dataset in one call (PPO's ``n_epochs``, BC epochs, discriminator updates per round):
#: the package's are 1 to 50; a count far beyond costs time rather than memory, so it is bounded too
MAX_EPOCHS = 10**6
#: env steps a file may count (the counters of a generator, a warm-up): int64's range halved, beyond any run
MAX_TIMESTEPS = 2**62
#: records of one tensor member (a torch file is a zip of one record per storage: the package's largest hold a few
#: hundred), counted from its end record before torch reads it
MAX_MEMBER_RECORDS = 2**16


def mlp_parameters(in_dim: int, widths: Sequence[int], out_dim: int = 0) -> int:
    """The weights and biases of a fully connected net ``in_dim -> widths... -> out_dim`` (``out_dim = 0``: no output
    layer), as torch's ``nn.Linear`` layers hold them.

    :param in_dim: the input's width
    :param widths: the hidden layers' widths
    :param out_dim: the output layer's width (0 for none)
    """
    sizes = [int(in_dim), *(int(w) for w in widths)] + ([int(out_dim)] if out_dim else [])
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


__all__ = [
    "MAX_ACTIONS",
    "MAX_AGENTS",
    "MAX_BATCH_SIZE",
    "MAX_ENVS",
    "MAX_ENV_ENTRIES",
    "MAX_EPOCHS",
    "MAX_HIDDEN_LAYERS",
    "MAX_HIDDEN_SIZE",
    "MAX_MEMBER_BASE",
    "MAX_MEMBER_RATIO",
    "MAX_MEMBER_RECORDS",
    "MAX_NET_PARAMETERS",
    "MAX_N_STEPS",
    "MAX_OBS_DIM",
    "MAX_ROLLOUT_STEPS",
    "MAX_ROLLOUT_VALUES",
    "MAX_SPACE_DIMS",
    "MAX_TIMESTEPS",
    "MAX_ZIP_MEMBERS",
    "mlp_parameters",
]
