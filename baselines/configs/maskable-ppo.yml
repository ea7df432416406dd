# MaskablePPO (sb3-contrib) hyperparameters, rl-zoo style (see ppo.yml for the keys). The env's
# action_masks() masks the moves that would leave the robot's workspace.
default:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.01
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    measurement_cost: 0.01
