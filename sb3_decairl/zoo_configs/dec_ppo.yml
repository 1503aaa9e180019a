# rl-zoo3 hyperparameters for DecPPO (``python -m sb3_decairl.zoo train --algo dec_ppo ...``).
#
# Feeding: trial 12 of the Optuna study benchmarks/results/zoo_sweep_dec_ppo_feeding.* (20 trials of 200k env
# steps, objective the mean reward of 10 deterministic evaluation episodes at the end of the trial). It replaced
# rl-baselines3-zoo's gSDE PPO settings for PyBullet (the HalfCheetahBulletEnv-v0 "&pybullet-defaults" entry
# with the update sized for 2 cores, 2M steps) after both were trained side by side on three fresh seeds for the
# study's budget (benchmarks/zoo_entry_check.py, results in benchmarks/results/zoo_entry_check_dec_ppo_feeding.*):
# at the end of 200k steps this entry's team is at the scripted expert's reward (about 150) in each of the three
# seeds checked; the old entry's below zero (at a tenth of its own 2M-step budget). No gSDE: the study drew use_sde=False for its best trials. n_timesteps is the budget the
# entry was checked at; n_envs stays 8 in one process (DummyVecEnv: subprocess workers lose on 2 cores).
sb3_decairl/Feeding-v0:
  normalize: true
  n_envs: 8
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 2e5
  batch_size: 1024
  n_steps: 512
  gamma: 0.95
  gae_lambda: 0.99
  n_epochs: 10
  ent_coef: 0.0011019400512470845
  max_grad_norm: 0.5
  vf_coef: 0.5
  learning_rate: !!float 1.2579525957660714e-4
  use_sde: False
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.2950238645723098,
                       activation_fn=nn.Tanh,
                       net_arch=dict(pi=[128, 128], vf=[128, 128])
                       )"

# Onion sorting: discrete (MultiDiscrete, masked) actions, so no gSDE and no observation normalization
# (the observations are one-hot/categorical). DecPPO reads the env's action masks itself.
# Generic discrete-PPO settings, not tuned on this env.
sb3_decairl/OnionSorting-v0:
  n_envs: 8
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 2e5
  n_steps: 256
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.01
  learning_rate: !!float 1e-3
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
