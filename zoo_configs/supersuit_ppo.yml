# rl-zoo3 hyperparameters for SB3 PPO over SuperSuit's conversion on the AIRL reward (``sb3_decairl.baselines.SuperSuitPPO``); it converts the PettingZoo env behind the zoo's env itself:
# ``python -m sb3_decairl.zoo train --algo supersuit_ppo --env <id> --conf-file supersuit_ppo`` (a clone: ``--conf-file zoo_configs/supersuit_ppo.yml``).
# Entries are the class's package defaults (PPO's arguments and the discriminator's; the env copies it runs are n_envs), the budget of the
# Dec-AIRL headline rows, and ``demos``: a JointDemos ``.npz`` (relative to the working directory; record the
# onion demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`, the feeding ones as in dec_airl.yml).
# normalize must stay false (the discriminator and the demos share the raw observation space).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  policy: 'MlpPolicy'
  n_timesteps: !!float 3e5
  demos: onion_demos.npz

sb3_decairl/Feeding-v0:
  normalize: false
  n_envs: 8
  policy: 'MlpPolicy'
  n_timesteps: !!float 2e6
  demos: feeding_demos.npz
