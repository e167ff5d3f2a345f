"""Scenario genomes below every simulator: the gene tape a benchmark draws its scenario from
(`tape`), the seed streams of a run (`seeding`), the distance between scenarios (`distance`)
and the fixed-length encodings the environment-controlling baselines search (`encoders`)."""
