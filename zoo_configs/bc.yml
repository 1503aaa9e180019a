# rl-zoo3 hyperparameters for behaviour cloning per agent (``sb3_decairl.baselines.BC``); ``n_timesteps`` counts demonstration rows fitted:
# ``python -m sb3_decairl.zoo train --algo bc --env <id> --conf-file bc`` (a clone: ``--conf-file zoo_configs/bc.yml``).
# Entries are the class's package defaults (bc_batch_size, bc_lr and the actor net (policy_kwargs)), the budget of the
# Dec-AIRL headline rows, and ``demos``: a JointDemos ``.npz`` (relative to the working directory; record the
# onion demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`, the feeding ones as in dec_airl.yml).
# normalize must stay false (the discriminator and the demos share the raw observation space).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 3e5
  demos: onion_demos.npz

sb3_decairl/Feeding-v0:
  normalize: false
  n_envs: 8
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 2e6
  demos: feeding_demos.npz
