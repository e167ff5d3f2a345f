"""The paper's baselines, each simplified as its module says: the adversarial methods
(`adversary_spec`, `adversarial`, `adversarial_training`, `risk`) and the
environment-controlling curricula (`spdl`, `fpo`, `poet`)."""
