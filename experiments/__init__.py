"""Experiments: comparisons of methods over seeds and their analysis, apart from the algorithm.

A comparison is designed by a spec (`design`: rows, seeds, preset, overrides, paired starts,
expanded into one run config per row and seed) and lives in a comparison directory that
`store.ExperimentStore` owns as `gc_lib.results.run_store.RunStore` owns a run: run names,
layout, pooling a spec's records (`records`, `grid`) and keeping them. From the records: the
paper's tables (`comparison`, `report`), differences over seeds (`seed_comparison`) and paired
re-training (`paired`, `start_policies`), how each run ended (`run_outcomes`), a grid's progress
(`progress`), whether a restart repeats its record (`repetition`), which test scenarios the
policies fail (`failure_overlap`), curriculum retests (`retest`) and the curricula's map
(`curriculum_map`). Nothing here imports Prefect or MLflow (`tests/test_layers.py`).
"""
