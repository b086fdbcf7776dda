"""What the training tests share: a cheap env and a tiny TD3 config for it."""

ENV_ID = "Pendulum-v1"
#: A TD3 agent small enough to train for a few hundred steps in a test.
TINY = {
    "agent": {"learning_rate": 1e-3, "buffer_size": 10_000, "batch_size": 32, "learning_starts": 32, "gamma": 0.98},
    "gradient_threshold": None,
    "networks": {"actor": [16], "critic": {"joint": [16]}},
}
