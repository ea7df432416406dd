# PPO fine-tuning of the imitation policy (hig_env.finetune): the actor starts as the
# imitation MLP, the critic is fitted to the imitation policy's returns first, and a KL term
# toward the imitation policy decays linearly to 0. rl-zoo style: a `default` entry, env
# entries laid over it key by key. Keys: the fields of hig_env.finetune.FinetuneConfig, and
# env_kwargs (laid over the imitation policy's env arguments; the split is always "train").
# Settings chosen on held-out training-split episodes (docs/NOTES.md, 2026-12-24).
default:
  timesteps: 100000
  n_envs: 16
  n_steps: 128
  epochs: 4
  batch_size: 512
  learning_rate: !!float 3e-5
  critic_learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  vf_coef: 0.5
  ent_coef: 0.0
  kl_coef: 1.0
  kl_anneal: 0.5
  max_grad_norm: 0.5
  value_warmup_steps: 16000
  value_epochs: 10
  val_episodes: 60
  eval_every: 10
  workers: 2
