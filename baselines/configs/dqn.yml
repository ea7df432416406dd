# DQN hyperparameters, rl-zoo style (see ppo.yml for the keys). Discrete(18) actions only.
default:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  buffer_size: 100000
  learning_starts: 5000
  batch_size: 128
  learning_rate: !!float 1e-4
  gamma: 0.99
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 2000
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  normalize: false
  policy_kwargs: "dict(net_arch=[128, 128])"
  env_kwargs:
    measurement_cost: 0.01
