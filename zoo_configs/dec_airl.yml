# rl-zoo3 hyperparameters for DecAIRL (``python -m sb3_decairl.zoo train --algo dec_airl ...``).
#
# ``demos`` is the path of a JointDemos ``.npz`` (relative to the working directory), e.g. recorded
# from the scripted expert (the feeding domain's, 4 env copies):
#
#   sb3-decairl record --env feeding --pairs 100000 --seed 0 --output feeding_demos.npz
#
# (written after the feeding recipe's step on them, sb3_decairl.envs.feeding.training.weigh_swing_starts, which holds
# each episode of the expert's rare swing start 10 times; the feeding entry below is trained on those).
#
# normalize must stay false: the zoo's VecNormalize would scale the rewards DecAIRL relabels and put its
# statistics in a pickle; DecAIRL normalizes the observations itself (normalize_obs) and keeps the statistics in
# its own file. The feeding entry is the package's feeding run, sb3_decairl.envs.feeding.training's
# FEEDING_TRAINING_ENV_KWARGS (the robot's perception model, in env_kwargs) and FEEDING_DEC_AIRL_CONFIG, from which
# the block below is generated (edit the recipe, then run python -m sb3_decairl.zoo_presets): a BC warm start, then
# adversarial fine-tuning that keeps it (docs/design.md, 3.1).
# The 20-trial Optuna study of 200k-step trials (benchmarks/results/zoo_sweep_dec_airl_feeding.*) did not replace
# it: its best trial won at 200k steps, but in the deployment condition this entry at its own budget has the
# better median and worst seed (zoo_entry_check_dec_airl_feeding_deployed_*.json, README).
# vec_env and n_workers (2 worker processes of 4 env copies) apply where DecAIRL builds the env from the id; under
# rl-zoo3, which builds the VecEnv itself, DecAIRL takes that one (the zoo's --vec-env) and they are ignored.
# BEGIN generated from the package's recipe by `python -m sb3_decairl.zoo_presets`: edit the recipe, not this
sb3_decairl/Feeding-v0:
  normalize: false
  n_timesteps: 746672
  policy: DecMlpPolicy
  demos: feeding_demos.npz
  env_kwargs:
    perception_episode_offset: 0.15
    perception_noise: 0.01
  n_envs: 8
  vec_env: subproc
  n_workers: 2
  bc_epochs: 20
  bc_lr: 0.001
  bc_coef: 1.0
  normalize_obs: true
  freeze_obs_stats: true
  normalize_gen_reward: true
  gen_reward: shaped
  actor_warmup_steps: 60000
  warmup_learning_rate: 0.0003
  learning_rate: !!float 3e-05
  target_kl: 0.02
  demo_batch_size: 1024
  n_disc_updates_per_round: 4
  disc_lr: 0.0003
  reward_hid_sizes: [256, 256]
  n_steps: 256
  batch_size: 512
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.ReLU, log_std_init=-3.2)"
# END generated

# The onion line with the package defaults (record demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 3e5
  demos: onion_demos.npz
