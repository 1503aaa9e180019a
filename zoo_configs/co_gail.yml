# rl-zoo3 hyperparameters for Co-GAIL (``sb3_decairl.baselines.CoGAIL``):
# ``python -m sb3_decairl.zoo train --algo co_gail --env <id> --conf-file co_gail`` (a clone: ``--conf-file zoo_configs/co_gail.yml``).
# Entries are the class's package defaults (its defaults (the official code's, scaled to the budget; see its docstring)), the budget of the
# Dec-AIRL headline rows, and ``demos``: a JointDemos ``.npz`` (relative to the working directory; record the
# onion demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`, the feeding ones as in dec_airl.yml).
# normalize must stay false (the discriminator and the demos share the raw observation space).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  n_timesteps: !!float 3e5
  demos: onion_demos.npz

sb3_decairl/Feeding-v0:
  normalize: false
  n_envs: 8
  n_timesteps: !!float 2e6
  demos: feeding_demos.npz
