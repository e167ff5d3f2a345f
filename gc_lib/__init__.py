"""The Genetic Curriculum algorithm and its benchmarks, free of any orchestration or tracking.

Usable from a notebook or any orchestrator: nothing here imports Prefect or MLflow. The
sub-packages are layers, each importing only from those before it:

``system`` → ``genome`` → ``benchmarks`` → ``rl`` → ``ga`` → ``baselines`` → ``methods`` →
``results``

(`tests/test_layers.py` checks that no import runs the other way). Comparisons of runs and
their analysis live apart, in the ``experiments`` package.
"""
