# A2C hyperparameters, rl-zoo style (see ppo.yml for the keys).
default:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  n_steps: 16
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_0.0007
  ent_coef: 0.01
  vf_coef: 0.5
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    measurement_cost: 0.01
