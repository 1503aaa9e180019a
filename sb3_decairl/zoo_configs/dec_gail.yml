# rl-zoo3 hyperparameters for decentralized GAIL (``sb3_decairl.baselines.DecGAIL``):
# ``python -m sb3_decairl.zoo train --algo dec_gail --env <id> --conf-file dec_gail`` (a clone: ``--conf-file zoo_configs/dec_gail.yml``).
# Entries are the class's package defaults (the DecAIRL arguments and its DecPPO generator, with GAIL's discriminator:
# grad_penalty 10), the budget of the Dec-AIRL headline rows, and ``demos``: a JointDemos ``.npz`` (relative to the
# working directory; record the onion demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`).
# normalize must stay false (the discriminator and the demos share the raw observation space).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 3e5
  demos: onion_demos.npz
