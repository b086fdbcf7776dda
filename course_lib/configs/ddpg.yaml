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
  # With --init-from (stage 2: from the stage-1 walker, trained on the original's reward, to the
  # course's reward): fine-tuned by gradient, DDPG lost the walk under every fall cost tried, so
  # this stage is lesson 3's evolution strategy around the walker's actor (the distribution's mean
  # is returned); the walker's DDPG actor and critic are the loop's gradient-trained half.
  warm_start:
    method: es
    agent:
      actor_learning_rate: 1.0e-4
      critic_learning_rate: 1.0e-3
  es:                            # lesson 3's loop (es_td3.yaml) with the biped's narrow warm-start
    population_size: 25          # search, but each actor scored over 2 episodes of 30 s instead of
    percentage_elite_size: 50    # 5 of the env's 10 s: the walker's gait drifts slowly towards a
    max_generations: 60          # fall (1 in 100 within 10 s, 20 in 100 within 30 s), which
    max_steps_per_episode: 1200  # selection sees in 30 s and hardly in 10
    train_epochs: 50
    evaluations_per_individual: 2
    population_update_method: WeightedMixing
    initial_standard_deviation: 0.01
    initial_standard_deviation_bias: 0.01
    damping: 1.0e-4
    gradient_steps_per_epoch: 41
    score_averaging_window_length: 10
    stop_training_criteria: GenerationReward
    stop_training_value: 300.0
    returned_policy: MeanPolicy
    parallel_backend: processes
    num_workers: 2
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
