# ES-TD3 (evolution strategy + TD3, after CEM-RL), keyed by env id.
# `agent`, `gradient_threshold` and `networks` build the TD3 agent (build_agent("td3", env, config=...));
# `es` holds the evolution-strategy options (ESTrainingOptions.from_dict). Noise values are in
# action units, as in td3.yaml. How the biped's were chosen, and what else was tried:
# models/biped/README.md.
#
# Pendulum-v1: the quick demonstration (and the test suite's learning check): small networks and
# population.
Pendulum-v1:
  agent:
    learning_rate: 1.0e-3        # actor and critics, CEM-RL's reference value
    buffer_size: 200000
    batch_size: 128
    gamma: 0.98
    tau: 0.005
    policy_delay: 2
    target_policy_noise: 0.4     # action units: 0.2 of the [-2, 2] N m half range, as in CEM-RL
    target_noise_clip: 1.0       # action units: 0.5 of the half range
    learning_starts: 200         # the first generation's transitions come before any update
  gradient_threshold: null       # no per-parameter clip: Pendulum's returns are in the hundreds
  networks:
    actor: [64, 64]
    critic: {joint: [64, 64]}    # the stock [observation, action] critic
  es:
    population_size: 6
    percentage_elite_size: 50
    max_generations: 10          # the budget of generations: time for the TD3 actor to learn and pull the elite
    max_steps_per_episode: 200
    train_epochs: 60
    evaluations_per_individual: 1
    population_update_method: WeightedMixing
    initial_standard_deviation: 0.25
    initial_standard_deviation_bias: 0.25
    score_averaging_window_length: 5
    stop_training_criteria: AverageReward
    stop_training_value: -200.0
    returned_policy: BestPolicy

# BipedWalk-v0: the lesson. The TD3 agent is the original's (its createTD3Agent / createNetworks
# helpers), and so are the ES options marked so.
course_lib/BipedWalk-v0:
  agent:
    learning_rate: 1.0e-3        # actor and critics, as in the original
    buffer_size: 1000000
    batch_size: 256
    gamma: 0.99
    tau: 0.005                   # target smoothing factor
    policy_delay: 2
    target_policy_noise: 0.2     # action units ([-1, 1] normalised torques)
    target_noise_clip: 0.5
    learning_starts: 1000
  exploration:                   # plain TD3's (the comparison run); ES-TD3 evaluates greedily
    type: ou
    std: 0.1
    mean_attraction: 1.0
  gradient_threshold: 1.0
  l2_regularization: {actor: 1.0e-5, critic: 2.0e-4}
  networks:
    actor: [400, 300]
    # observation 400-300 and action 300, added (the original's addition layer), ReLU, Q
    critic: {observation: [400, 300], action: [300], joint: [], merge: add}
    output_init: 5.0e-3          # last layers drawn in +/-5e-3, as the original's networks
  es:
    population_size: 25          # as in the original
    percentage_elite_size: 50    # as in the original
    max_generations: 2000
    max_steps_per_episode: 400   # the env's 10 s
    train_epochs: 50             # as in the original
    evaluations_per_individual: 1
    population_update_method: WeightedMixing   # as in the original
    initial_standard_deviation: 0.25           # as in the original
    initial_standard_deviation_bias: 0.25      # as in the original
    score_averaging_window_length: 10
    stop_training_criteria: GenerationReward   # as in the original: a generation reward of 250
    stop_training_value: 250.0
    returned_policy: BestPolicy  # as in the original
    parallel_backend: processes
    num_workers: null             # the cores less one: the training process learns while the workers evaluate
  warm_start_es:                 # with --init-from (from an agent that already walks): these replace those of `es`
    max_generations: 60          # the budget of generations for the warm-started stage
    initial_standard_deviation: 0.01         # a narrow search, near the walking actor
    initial_standard_deviation_bias: 0.01
    damping: 1.0e-4              # the variance floor it starts from (1e-3 by default)
    common_resets: true          # every actor of a generation on the same resets: ranked by its gait, not its luck
    evaluations_per_individual: 2  # episodes each actor is scored over (its fitness: their mean)
    max_steps_per_episode: 1200  # 30 s episodes for the search (the env's 10 s lengthened; the bar keeps 10 s)
    gradient_steps_per_epoch: 41   # mini-batches an epoch: what one 10 s episode per actor fills
    returned_policy: MeanPolicy  # the distribution's mean
