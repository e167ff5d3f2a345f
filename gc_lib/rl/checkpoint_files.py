"""The names of a checkpoint's files (an epoch directory's agents), apart from the code that
reads and writes them so that the run directory's owner (`gc_lib.results.run_store`) can name
them without importing torch or JAX: a command that only checks its input stays quick."""

POLICY = "policy"
"""Checkpoint name of the protagonist (the agent being made robust)."""
ADVERSARY = "adversary"
"""Checkpoint name of the adversary of the adversarial methods."""
POLICY_FILE = f"{POLICY}.zip"
"""The protagonist's agent as Stable-Baselines3 saves it (networks and optimisers)."""
BUFFER_SUFFIX = ".buffer.pkl"
"""A checkpoint's replay buffer: ``<name>.buffer.pkl`` beside ``<name>.zip``."""
ACTOR_FILE = "actor.npz"
"""The actor's weights alone, as a kept record holds them (`gc_lib.rl.actor_file`)."""
