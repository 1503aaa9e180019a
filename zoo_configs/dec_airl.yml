# rl-zoo3 hyperparameters for DecAIRL (``python -m sb3_decairl.zoo train --algo dec_airl ...``).
#
# ``demos`` is the path of a JointDemos ``.npz`` (relative to the working directory), e.g. recorded
# from the scripted expert:
#
#   python -c "import sb3_decairl; from stable_baselines3.common.vec_env import DummyVecEnv; \
#   from sb3_decairl.common.joint_env import make_joint_vec_env; from sb3_decairl.envs.feeding import FeedingEnv; \
#   from sb3_decairl.envs.feeding_expert import FeedingScriptedExpert; from sb3_decairl.common.demos import JointDemos; \
#   v = make_joint_vec_env(FeedingEnv, n_envs=4, seed=0); \
#   JointDemos.record(v, FeedingScriptedExpert(v.envs), n_pairs=100000, seed=0).save('feeding_demos.npz')"
#
# normalize must stay false: the discriminator sees the rollout observations and the (raw) demos in
# the same space, and the generator's reward is relabelled by DecAIRL (VecNormalize's reward scaling
# would be discarded, its observation scaling would put rollouts and demos in different spaces).
# Everything besides the DecAIRL arguments (demos, demo_batch_size, n_disc_updates_per_round,
# disc_lr, gen_reward, reward_hid_sizes) goes to the DecPPO generator.
sb3_decairl/Feeding-v0:
  normalize: false
  n_envs: 8
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 2e6
  demos: feeding_demos.npz
  demo_batch_size: 1024
  n_disc_updates_per_round: 4
  disc_lr: !!float 3e-4
  gen_reward: airl
  reward_hid_sizes: [256, 256]
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]))"

# The onion line with the package defaults (record demos with `sb3-decairl record --pairs 10000 --output onion_demos.npz`).
sb3_decairl/OnionSorting-v0:
  normalize: false
  n_envs: 32
  policy: 'DecMlpPolicy'
  n_timesteps: !!float 3e5
  demos: onion_demos.npz
