# rl-zoo3 hyperparameters for MA-AIRL (``sb3_decairl.baselines.MAAIRL``):
# ``python -m sb3_decairl.zoo train --algo ma_airl --env <id> --conf-file ma_airl`` (a clone: ``--conf-file zoo_configs/ma_airl.yml``).
# Entries are the class's package defaults (the DecAIRL arguments, its generator's (DecPPO with one critic per agent; actors on the global state)), the budget of the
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
