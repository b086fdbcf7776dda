# ES-TD3 (evolution strategy + TD3, after CEM-RL), keyed by env id.
# `agent`, `gradient_threshold` and `networks` build the TD3 agent (build_agent("td3", env, config=...));
# `es` holds the evolution-strategy options (ESTrainingOptions.from_dict). Noise values are in
# action units, as in td3.yaml.
#
# Pendulum-v1: the quick demonstration (and the test suite's learning check). Small networks and
# population; the TD3 actor learns within about ten generations and pulls the elite.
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
    max_generations: 10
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

# BipedWalk-v0: the lesson (the original's options: population 25, elite 50 %, 50 train epochs,
# weighted mixing, initial standard deviations 0.25, stop at a generation reward of 250, best
# policy returned). The TD3 agent is the original's (its createTD3Agent / createNetworks helpers).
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
    population_size: 25
    percentage_elite_size: 50
    max_generations: 2000
    max_steps_per_episode: 400
    train_epochs: 50
    evaluations_per_individual: 1
    population_update_method: WeightedMixing
    initial_standard_deviation: 0.25
    initial_standard_deviation_bias: 0.25
    score_averaging_window_length: 10
    stop_training_criteria: GenerationReward
    stop_training_value: 250.0
    returned_policy: BestPolicy
    parallel_backend: processes
    num_workers: 2
  # With --init-from (a warm start from an agent that already walks): a narrow search
  # distribution (std 0.01, and a variance floor of 1e-4 instead of 1e-3, whose std of 0.03
  # already makes most actors near the walking one fall), so that the population starts near
  # the walking actor instead of scattering it. Each actor's fitness is its mean over 2 episodes
  # of 30 s (the env's 10 s limit lengthened for the search only): an actor that falls 1 time in
  # 100 within 10 s is rarely caught by 10 s episodes, and falls about 3 times as often within 30 s,
  # so selection can see safety. The TD3 updates stay those of one 10 s episode per actor (41
  # mini-batches an epoch). The distribution mean is returned, the policy a whole elite agrees
  # on, rather than the luckiest single episode.
  warm_start_es:
    initial_standard_deviation: 0.01
    initial_standard_deviation_bias: 0.01
    damping: 1.0e-4
    evaluations_per_individual: 2
    max_steps_per_episode: 1200
    gradient_steps_per_epoch: 41
    returned_policy: MeanPolicy
