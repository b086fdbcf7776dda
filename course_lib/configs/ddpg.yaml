# DDPG hyperparameters, keyed by env id (rl-baselines3-zoo style). DDPG is SB3's DDPG: TD3
# with one critic, no policy delay and no target policy smoothing.
course_lib/QuadrupedWalk-v0:
  agent:
    learning_rate: 1.0e-3        # actor and critic, as in the original
    buffer_size: 1000000
    batch_size: 256
    gamma: 0.99
    tau: 0.001                   # target smoothing factor, as in the original
    learning_starts: 1000
    train_freq: 2                # one update every 2 env steps: about twice the env steps per
    gradient_steps: 1            # second, and no slower learning per step (measured)
  exploration:
    type: ou                     # Ornstein-Uhlenbeck, at the agent's sample time
    std: 0.1                     # action units ([-1, 1] normalised torques)
    mean_attraction: 1.0
  gradient_threshold: 1.0
  warm_start:                    # with --init-from: an actor and critic trained on another reward
    critic_warmup_steps: 20000   # the actor waits while the critic learns this reward's values
    agent:
      actor_learning_rate: 1.0e-4  # then it changes slowly: at 1e-3 the walker forgot how to walk
      critic_learning_rate: 1.0e-3
  networks:
    actor: [256, 256]
    critic: {observation: [256], action: [256], joint: [256]}
  training:
    max_episodes: 10000
    max_steps_per_episode: 400
    score_averaging_window_length: 250
    stop_training_criteria: EvaluationStatistic
    stop_training_value: 300.0
    checkpoint_frequency: 25
    checkpoint_min_interval_s: 120   # the 1e6-transition replay buffer is ~400 MB to write
  evaluator:
    evaluation_frequency: 25
    num_episodes: 5
