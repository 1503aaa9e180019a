# rl-zoo3 hyperparameters for DecPPO (``python -m sb3_decairl.zoo train --algo dec_ppo ...``).
#
# Feeding: rl-baselines3-zoo's gSDE-tuned PPO settings for PyBullet (hyperparams/ppo.yml, the
# HalfCheetahBulletEnv-v0 "&pybullet-defaults" entry: gSDE with sde_sample_freq 4, log_std_init -2,
# ReLU 256x256, no ortho init, gamma 0.99, gae_lambda 0.9, clip 0.4, normalized observations and
# rewards), with SB3's MlpPolicy replaced by the decentralized DecMlpPolicy, and the update sized for a
# 2-core machine: the zoo's n_envs 16 / n_steps 512 / batch 128 / 20 epochs spends 1,280 gradient steps
# on every 8,192 env steps, which on one core costs more than the simulation itself (DecPPO at 0.2x of
# the env's speed, benchmarks/feeding_throughput.py). Here 8 envs in one process (DummyVecEnv: subprocess
# workers lose on 2 cores), batch 512 and 5 epochs (40 gradient steps per 4,096 env steps) with a
# learning rate raised from 3e-5 to 1e-4 to make up for the fewer steps.
sb3_decairl/Feeding-v0:
  normalize: true
  n_envs: 8
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 2e6
  batch_size: 512
  n_steps: 512
  gamma: 0.99
  gae_lambda: 0.9
  n_epochs: 5
  ent_coef: 0.0
  sde_sample_freq: 4
  max_grad_norm: 0.5
  vf_coef: 0.5
  learning_rate: !!float 1e-4
  use_sde: True
  clip_range: 0.4
  policy_kwargs: "dict(log_std_init=-2,
                       ortho_init=False,
                       activation_fn=nn.ReLU,
                       net_arch=dict(pi=[256, 256], vf=[256, 256])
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
