"""The records of the model files' JSON members, one per format (what :mod:`~sb3_decairl.persistence.schema` checks):
each field's type and range, its size bounded by :mod:`sb3_decairl.common.limits`. A trainer's settings are not here:
its config (:mod:`sb3_decairl.configs`) gives their entries, and the ``*_FIELDS`` records below hold the other fields
of those files."""

from __future__ import annotations

from sb3_decairl.common.limits import (MAX_ACTIONS, MAX_AGENTS, MAX_BATCH_SIZE, MAX_ENV_ENTRIES, MAX_ENVS, MAX_EPOCHS,
                                       MAX_HIDDEN_LAYERS, MAX_HIDDEN_SIZE, MAX_N_STEPS, MAX_OBS_DIM, MAX_SPACE_DIMS,
                                       MAX_TIMESTEPS)
from sb3_decairl.persistence.specs import (Bool, ClassName, Int, ListOf, Nullable, Object, OneOf, Real, RealArray, Record,
                                           Spec, Text, Wrapped)

#: activation names the reward nets and discriminators write (``reward_nets.activation_name``)
REWARD_NET_ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu", "silu")
#: generator rewards DecAIRL and SuperSuitPPO write (``dec_airl.airl.GEN_REWARDS``)
GEN_REWARDS = ("airl", "softplus", "shaped")
#: what a DecActorCriticPolicy's actors read (``dec_ppo.policies.ACTOR_OBS_CHOICES``)
ACTOR_OBS = ("local", "global")
#: seeds as numpy and SB3's ``set_random_seed`` take them
MAX_SEED = 2**32 - 1
# The nets are built (and their weights initialised) and the rollout buffer allocated before the tensors are compared
# with them, so every size that decides how much memory they take has an upper bound here, from
# :mod:`sb3_decairl.common.limits` (MAX_HIDDEN_SIZE, the widest hidden layer, is imported from there and kept
# under its name here): a hand-edited width of 10**6 or n_envs of 10**9 is refused before anything is allocated.



def _hidden_sizes() -> ListOf:
    return ListOf(Int(1, MAX_HIDDEN_SIZE), max_len=MAX_HIDDEN_LAYERS)


def _schedule(minimum: float | None) -> Spec:
    """A learning-rate or clip-range value: a number, or a sampled schedule (``values.schedule_to_json``)."""
    number = Real(minimum)
    return OneOf(number, Wrapped("__schedule__", ListOf(number, min_len=2)),
                 expected=f"{number.expected}, or {{'__schedule__': [2 or more such numbers]}}")


SEED = Nullable(Int(0, MAX_SEED))
LAYOUT = Object()  # every field is checked by AgentLayout.from_dict, which names it
LAYOUT_VALUE = Wrapped("__agent_layout__", LAYOUT)
_NET_ARCH = OneOf(_hidden_sizes(), Record({}, {"pi": _hidden_sizes(), "vf": _hidden_sizes()}),
                  expected=f"a list of at most {MAX_HIDDEN_LAYERS} ints in [1, {MAX_HIDDEN_SIZE}] or "
                           "{'pi': [...], 'vf': [...]} of them")
_OPTIMIZER_KWARGS = Object(OneOf(Real(), Bool(), Wrapped("__tuple__", ListOf(Real())), Nullable(Bool()),
                                   expected="a finite number, true/false, null or a tuple of finite numbers"))
SPACE = OneOf(
    Record({"type": Text(("Box",)), "low": RealArray(allow_inf=True), "high": RealArray(allow_inf=True),
            "shape": ListOf(Int(0, MAX_OBS_DIM), max_len=MAX_SPACE_DIMS), "dtype": Text()}),
    Record({"type": Text(("Discrete",)), "n": Int(1, MAX_ACTIONS)}, {"start": Int()}),
    Record({"type": Text(("MultiDiscrete",)), "nvec": ListOf(Int(1, MAX_ACTIONS), min_len=1, max_len=MAX_ACTIONS)}),
    expected="a Box, Discrete or MultiDiscrete space as values.space_to_json writes it",
)

#: ``policy_kwargs`` keys of SB3's ActorCriticPolicy and the package's policies; others go to the policy class, whose
#: constructor refuses what it does not take
POLICY_KWARGS = Nullable(Record({}, {
    "net_arch": _NET_ARCH,
    "activation_fn": ClassName("activation"),
    "ortho_init": Bool(),
    "use_sde": Bool(),
    "log_std_init": Real(),
    "full_std": Bool(),
    "use_expln": Bool(),
    "squash_output": Bool(),
    "features_extractor_class": ClassName("features_extractor"),
    "features_extractor_kwargs": Nullable(Object()),
    "share_features_extractor": Bool(),
    "normalize_images": Bool(),
    "optimizer_class": ClassName("optimizer"),
    "optimizer_kwargs": Nullable(_OPTIMIZER_KWARGS),
    "agent_layout": LAYOUT_VALUE,
    "actor_obs": Text(ACTOR_OBS),
    "share_parameters": Bool(),
    "group_actors": Nullable(Bool()),
    "latent": Object(),  # CoGAILPolicy: LatentCodeLayout.from_dict reads it
    "recognition_hidden": Int(1, MAX_HIDDEN_SIZE),
}, extra=True))


def generator_spec(learning_rate: Spec | None = None) -> Record:
    """A DecPPO (or SB3 PPO) as ``json_state.dec_ppo_to_json`` writes it.

    :param learning_rate: the spec of ``hyperparameters.learning_rate`` (default: a finite number >= 0 or a schedule)
    """
    hyperparameters = Record({}, {
        "learning_rate": learning_rate or _schedule(0.0),
        "n_steps": Int(1, MAX_N_STEPS),
        "batch_size": Int(1, MAX_BATCH_SIZE),
        "n_epochs": Int(1, MAX_EPOCHS),
        "gamma": Real(0.0, 1.0),
        "gae_lambda": Real(0.0, 1.0),
        "clip_range": _schedule(0.0),
        "clip_range_vf": Nullable(_schedule(0.0)),
        "normalize_advantage": Bool(),
        "ent_coef": Real(),
        "vf_coef": Real(0.0),
        "max_grad_norm": Real(0.0, allow_inf=True),
        "use_sde": Bool(),
        "sde_sample_freq": Int(-1),
        "rollout_buffer_class": Nullable(ClassName("rollout_buffer")),
        "rollout_buffer_kwargs": Nullable(Object()),
        "target_kl": Nullable(Real(0.0, strict=True)),
        "stats_window_size": Int(1),
        "tensorboard_log": Nullable(Text()),
        "policy_kwargs": POLICY_KWARGS,
        "verbose": Int(0, 2),
        "seed": SEED,
    }, extra=True)  # others are refused by dec_ppo_from_json, which knows this SB3's PPO arguments
    return Record(
        {
            "policy_class": ClassName("policy"),
            "hyperparameters": hyperparameters,
            "observation_space": SPACE,
            "action_space": SPACE,
            "n_envs": Int(1, MAX_ENV_ENTRIES),
            "counters": Record({
                "num_timesteps": Int(0, MAX_TIMESTEPS),
                "_total_timesteps": Int(0, MAX_TIMESTEPS),
                "_num_timesteps_at_start": Int(0, MAX_TIMESTEPS),
                "_n_updates": Int(0, MAX_TIMESTEPS),
                "_episode_num": Int(0, MAX_TIMESTEPS),
                # below 0 once training ran past its planned total (the committed models have -0.001)
                "_current_progress_remaining": Real(),
            }),
        },
        {"ep_info_buffer": ListOf(Record({}, {"r": Real(), "l": Real(0.0), "t": Real(0.0)}))},
    )


def _reward_net_spec() -> Record:
    return Record({
        "hid_sizes": _hidden_sizes(),
        "potential_hid_sizes": Nullable(_hidden_sizes()),
        "activation": Text(REWARD_NET_ACTIVATIONS),
        "normalize_input": Bool(),
        "gamma": Real(0.0, 1.0),
    })


_OBS_NORMALIZATION = Nullable(Record({
    "mean": ListOf(Real()), "var": ListOf(Real(0.0)), "count": Real(0.0), "clip_obs": Real(0.0, strict=True),
    "epsilon": Real(0.0, strict=True), "training": Bool(),
}))
_LEARNING_RATE = Real(0.0)

#: DecAIRL's file (``sb3_decairl.DecAIRL/2``, DecAIRL's and MAAIRL's) without the trainer's settings, which
#: ``sb3_decairl.configs.DecAIRLConfig`` adds (their types, ranges and defaults are its fields'):
#: ``sb3_decairl.configs.DEC_AIRL_FILE`` is the whole schema
DEC_AIRL_FIELDS = Record(
    {
        "format": Text(),
        "seed": SEED,
        "reward_net": _reward_net_spec(),
        "layout": LAYOUT,
        "generator": generator_spec(),
        # numpy's and Python's setstate check the states themselves
        "random_state": Record({"demo_sampling": Object(), "numpy_global": ListOf(Spec()), "python_global": ListOf(Spec())},
                               {"reward_net_sampling": Object()}),
    },
    {
        # a trainer class of the DecAIRL family (the loaders compare it with their own class's name)
        "algorithm": Text(),
        "bc_done": Bool(),
        "bc_balance_states": Bool(),  # the earlier form of bc_state_weights
        "gen_reward_stats": Nullable(Record({"mean": Real(), "var": Real(0.0), "count": Real(0.0)})),
        "obs_normalization": _OBS_NORMALIZATION,
        # the learned reward is a net of its own (DecAIRL's separate_reward_net; files without it: False)
        "separate_reward_net": Bool(),
    },
)

#: DecGAIL's file (``sb3_decairl.DecGAIL/1``) without its settings (``sb3_decairl.configs.DecGAILConfig``'s): DecAIRL's
#: fields, every one of them written (a format of its own has no earlier files), with the GAIL discriminator in place
#: of the shaped reward net
DEC_GAIL_FIELDS = Record({
    **DEC_AIRL_FIELDS.required,
    **{key: spec for key, spec in DEC_AIRL_FIELDS.optional.items() if key not in ("bc_balance_states", "separate_reward_net")},
    "reward_net": Record({"hid_sizes": _hidden_sizes(), "activation": Text(REWARD_NET_ACTIVATIONS),
                          "normalize_input": Bool()}),
})

#: Co-GAIL's file (``sb3_decairl.CoGAIL/1``) without its settings, which ``sb3_decairl.configs.CoGAILConfig`` adds
#: (``sb3_decairl.configs.CO_GAIL_FILE`` is the whole schema)
CO_GAIL_FIELDS = Record(
    {
        "format": Text(),
        "latent": Record({"layout": LAYOUT, "code_size": Int(1, MAX_OBS_DIM), "code_agent": Text()}),
        "discriminator": Record({"hid_sizes": _hidden_sizes(), "activation": Text(REWARD_NET_ACTIVATIONS),
                                 "normalize_input": Bool()}),
        "seed": SEED,
        "bc_done": Bool(),
        "n_rounds": Int(0),
        # the learning rate is checked by check_co_gail_learning_rate, which knows learning_rate_decay_from
        "generator": generator_spec(learning_rate=OneOf(Real(), Wrapped("__schedule__", ListOf(Real(0.0), min_len=2)),
                                                        expected="a finite number or a schedule")),
        "code_coef": Real(0.0),
        "inv_coef": Real(0.0),
    },
    {"learning_rate_decay_from": Nullable(_LEARNING_RATE)},  # files written before schedules were saved as such
)

#: BC's file (``sb3_decairl.BC/1``) without its settings, which ``sb3_decairl.configs.BCConfig`` adds
#: (``sb3_decairl.configs.BC_FILE`` is the whole schema)
BC_FIELDS = Record(
    {"format": Text(), "seed": SEED, "layout": LAYOUT, "generator": generator_spec()},
    {
        "algorithm": Text(),
        "bc_done": Bool(),
        "obs_normalization": _OBS_NORMALIZATION,
    },
)

#: DecPPO's own file (``sb3_decairl.DecPPO/1``): the generator of the trainers' files, alone
DEC_PPO = Record({"format": Text(), "generator": generator_spec()})

#: SuperSuitPPO's file (``sb3_decairl.SuperSuitPPO/1``) without its settings, which
#: ``sb3_decairl.configs.SuperSuitPPOConfig`` adds (``sb3_decairl.configs.SUPERSUIT_PPO_FILE`` is the whole schema)
SUPERSUIT_PPO_FIELDS = Record(
    {
        "format": Text(),
        "reward_hid_sizes": _hidden_sizes(),
        "seed": SEED,
        "layout": LAYOUT,
        "ppo": generator_spec(),
    },
    {
        # looked up in gymnasium's registry by supersuit_ppo._registered_env_id, which refuses anything else by name
        "env_id": Spec(),
        # the joint env copies: n_envs, named n_copies in files written before the rename (one of them, see
        # check_env_copies)
        "n_envs": Int(1, MAX_ENVS),
        "n_copies": Int(1, MAX_ENVS),
    },
)


def _local_policy_activations() -> tuple[str, ...]:
    """The ``torch.nn`` class names a LocalPolicy file may name (``LocalPolicy`` builds ``getattr(nn, name)``)."""
    from sb3_decairl.persistence.classes import ACTIVATION_CLASSES

    return tuple(cls.__name__ for cls in ACTIVATION_CLASSES)


LOCAL_POLICY = Record({
    "format": Text(),
    "config": Record(
        {
            "agent": Text(),
            "input_dim": Int(1, MAX_OBS_DIM),
            "actor_obs": Text(ACTOR_OBS),
            # [position in its group, group size]
            "agent_id": Nullable(ListOf(Int(0, MAX_AGENTS), min_len=2, max_len=2)),
            "pi_arch": _hidden_sizes(),
            "activation_fn": Text(_local_policy_activations()),
            "action_space": OneOf(Record({"n": Int(1, MAX_ACTIONS)}),
                                  Record({"low": ListOf(Real(), 1, MAX_ACTIONS), "high": ListOf(Real(), 1, MAX_ACTIONS)}),
                                  expected=f"{{'n': int in [1, {MAX_ACTIONS}]}} or {{'low': [...], 'high': [...]}} of 1 "
                                           f"to {MAX_ACTIONS} finite numbers"),
            "use_sde": Bool(),
            "dist_kwargs": Object(OneOf(Bool(), Real(), expected="true/false or a finite number")),
        },
        {"obs_norm": Nullable(Record({"clip_obs": Real(0.0, strict=True), "epsilon": Real(0.0)}))},
    ),
})
