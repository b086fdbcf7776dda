# SAC hyperparameters, keyed by env id (rl-baselines3-zoo style).
course_lib/KinovaBallBalance-v0:
  agent: &ball_agent
    actor_learning_rate: 1.0e-4   # as in the original
    critic_learning_rate: 5.0e-4  # as in the original (also used for the entropy coefficient)
    buffer_size: 1000000
    batch_size: 300               # mini-batch, as in the original
    learning_starts: 1000         # warm start: random actions before the first update
    gamma: 0.99
    tau: 0.005                    # target smoothing (not given by the original)
    train_freq: 1
    gradient_steps: 1
    ent_coef: auto                # entropy weight tuned towards the target entropy
  gradient_threshold: 1.0
  networks: &ball_networks
    actor: [128, 64]              # common trunk
    actor_mean_head: [32]         # mean path: 32 units, then the action mean
    actor_std: softplus           # std path: linear -> ReLU -> softplus, as in the original
    critic: {observation: [], action: [], joint: [128, 64, 32]}  # [obs, action] joined first
  training: &ball_training
    max_episodes: 6000
    max_steps_per_episode: 1000
    score_averaging_window_length: 100
    stop_training_criteria: EvaluationStatistic
    stop_training_value: 700.0
    checkpoint_frequency: 10
  evaluator: &ball_evaluator
    evaluation_frequency: 10      # episodes between evaluations (the original: 100): the bar is checked soon after it can pass
    num_episodes: 5

# Lesson 1's second agent (lesson ball_balance_robust): the same SAC on a new ball at every reset,
# its networks fed the ball's radius and mass divided by the nominal ball's (why:
# models/kinova_gen3/README.md, "Other balls").
ball_balance_robust:
  agent: *ball_agent
  gradient_threshold: 1.0
  networks:
    <<: *ball_networks
    observation_divisor: {20: 0.02, 21: 0.0027}   # ball radius / 20 mm, ball mass / 2.7 g: inputs of about 1
  training: *ball_training
  evaluator: *ball_evaluator
