# PPO hyperparameters in rl-baselines3-zoo style: one entry per env id; an env without an
# entry uses `default`, and an env entry is laid over `default` key by key.
# Keys: n_envs, n_timesteps, policy, normalize (false, true or a "dict(...)" of VecNormalize
# arguments), env_kwargs (HomotopicTrackingEnv arguments), policy_kwargs ("dict(...)"),
# and PPO's own arguments; "lin_<x>" is a schedule decaying linearly from x to 0.
# Each env entry merges `default` (`<<: *default`), so rl-zoo3, which reads one entry, sees it.
default: &default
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
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    measurement_cost: 0.01

# 1M steps per env id. The learned policies of docs/RESULTS.md ("Learned policies") come from
# the imitation recipe (dagger.yml), not from this file; PPO alone is slower to learn the task
# (docs/USAGE.md, "Training agents"). Throughput: docs/BENCHMARKS.md.
HomotopicTracking-Sim3-v0:
  <<: *default
  n_timesteps: !!float 1e6

HomotopicTracking-ATC-v0:
  <<: *default
  n_timesteps: !!float 1e6
