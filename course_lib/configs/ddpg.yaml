# DDPG hyperparameters, keyed by env id (rl-baselines3-zoo style). DDPG is SB3's DDPG: TD3
# with one critic, no policy delay and no target policy smoothing. How they were chosen, and
# what else was tried: models/quadruped/README.md.
course_lib/QuadrupedWalk-v0:
  agent:
    learning_rate: 1.0e-3        # actor and critic, as in the original
    buffer_size: 1000000         # replay buffer, transitions
    batch_size: 256              # mini-batch of each update
    gamma: 0.99                  # discount
    tau: 0.001                   # target smoothing factor, as in the original
    learning_starts: 1000        # env steps before the first update
    train_freq: 2                # one update every 2 env steps
    gradient_steps: 1            # gradient steps per update
  exploration:
    type: ou                     # Ornstein-Uhlenbeck, at the agent's sample time
    std: 0.1                     # action units ([-1, 1] normalised torques)
    mean_attraction: 1.0         # 1/s
  gradient_threshold: 1.0        # per-parameter L2 clip of the gradients
  warm_start:                    # with --init-from (stage 2: from the stage-1 walker to the course's reward)
    method: es                   # lesson 3's evolution strategy around the walker's actor, with `es` below
    agent:                       # the walker's DDPG actor and critic, the loop's gradient-trained half
      actor_learning_rate: 1.0e-4
      critic_learning_rate: 1.0e-3
  es:                            # stage 2's loop: lesson 3's (es_td3.yaml), with the biped's narrow warm-start search
    population_size: 25
    percentage_elite_size: 50
    max_generations: 60
    max_steps_per_episode: 1200  # 30 s episodes for the search (the env's 10 s lengthened; the bar keeps 10 s)
    train_epochs: 50
    evaluations_per_individual: 2  # episodes each actor is scored over
    population_update_method: WeightedMixing
    initial_standard_deviation: 0.01
    initial_standard_deviation_bias: 0.01
    damping: 1.0e-4              # the variance floor it starts from
    gradient_steps_per_epoch: 41   # mini-batches an epoch: what one 10 s episode per actor fills
    score_averaging_window_length: 10
    stop_training_criteria: GenerationReward
    stop_training_value: 300.0
    returned_policy: MeanPolicy  # the distribution's mean
    parallel_backend: processes
    num_workers: null             # the cores less one: the training process learns while the workers evaluate
  networks:
    actor: [256, 256]
    critic: {observation: [256], action: [256], joint: [256]}
  training:
    max_episodes: 10000
    max_steps_per_episode: 400
    score_averaging_window_length: 250
    stop_training_criteria: EvaluationStatistic
    stop_training_value: 300.0
    checkpoint_frequency: 25     # episodes
    checkpoint_min_interval_s: 120   # s at least between checkpoints: the 1e6-transition replay buffer is ~400 MB to write
  evaluator:
    evaluation_frequency: 25     # episodes
    num_episodes: 5
