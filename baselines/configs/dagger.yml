# The learning recipe (docs/RESULTS.md, "Learned policies"): behaviour cloning of the MCTS
# planner, then DAgger rounds in which the planner labels the states the network visits
# (hig_env.imitation). rl-zoo style: a `default` entry, env entries laid over it key by key.
# Keys: the fields of hig_env.imitation.ImitationConfig, and env_kwargs (HomotopicTrackingEnv
# arguments). The reward is the planner's objective realised: the trajectory gain net of its
# cost per measurement (0.1); node_map=True shows the network the planner's reachable nodes.
default:
  env_kwargs:
    reward_mode: trajectory
    measurement_cost: 0.1
    node_map: true
    # The ranked class view: the same observation on every dataset of a scene, so a policy
    # trained on synthetic data plays real data (docs/DESIGN.md section 10.6).
    class_view: ranked
  expert_gain: trajectory
  expert_iterations: 5000
  demo_episodes: 200
  dagger_rounds: 3
  dagger_episodes: 100
  val_episodes: 60
  epochs: 20
  dagger_epochs: 20
  batch_size: 256
  learning_rate: 0.001
  net_arch: [256, 256]
  activation: tanh
  # The expert's sensing actions (a few percent of the labels) weigh 6 in the loss.
  sense_weight: 6.0
  workers: 2
# Sim3: the plain cross-entropy (chosen on held-out training-split episodes, docs/RESULTS.md).
HomotopicTracking-Sim3-v0:
  sense_weight: 1.0
# ATC: sensing labels weigh 3 in the ranked view (chosen on held-out training-split episodes:
# weight 3 meets the planner's bounds there, weight 6 senses more; docs/NOTES.md).
HomotopicTracking-ATC-v0:
  sense_weight: 3.0
