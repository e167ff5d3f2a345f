"""Prefect flows: the Genetic Curriculum epoch loop, comparisons, re-training and deployments
(the CLI that starts them is the ``gcurriculum`` package).

Importing this package sets quiet defaults for Prefect before Prefect is imported (no
telemetry, no temporary-server banners); any setting the user exports wins.
"""

from flows import quiet

quiet.apply_defaults()
