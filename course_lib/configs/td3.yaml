# TD3 hyperparameters, keyed by env id (rl-baselines3-zoo style).
# Noise standard deviations and clips are in action units (volts for the water tank);
# the builder converts them to SB3's normalised [-1, 1] action scale.
course_lib/WaterTank-v0:
  agent:
    learning_rate: 1.0e-3        # actor and critic, as in the original
    buffer_size: 1000000
    batch_size: 256
    gamma: 0.99
    tau: 0.005                   # target smoothing factor (the toolbox default)
    policy_delay: 2              # actor and targets update every 2nd critic update
    target_policy_noise: 0.2     # target policy smoothing, action units
    target_noise_clip: 0.5       # action units
    learning_starts: 200         # random-action steps before the first update
    train_freq: 1
    gradient_steps: 1
  exploration:
    type: gaussian
    std: 0.5                     # V, as in the original
  gradient_threshold: 1.0        # per-parameter L2 clip, as in the original
  networks:
    actor: [128, 128]
    critic: {observation: [128], action: [8], joint: [128]}
    init: glorot                 # Glorot weights, zero biases: the original's layers (an 8-unit action path keeps its kinks at 0)
  training:
    max_episodes: 300
    max_steps_per_episode: 100
    score_averaging_window_length: 20
    stop_training_criteria: EvaluationStatistic
    stop_training_value: 0.0
  evaluator:
    evaluation_frequency: 10
    num_episodes: 1
