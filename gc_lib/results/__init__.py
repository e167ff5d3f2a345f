"""What one run leaves behind: the run directory (`run_store`, the only owner of its layout),
policies loaded from it (`policy_source`), its tables and plots (`reporting`), the replay of
its curricula by the next policy (`curriculum_retest`), the failure archive
(`failure_archive`) and the promotion gate (`promotion`). Comparisons of runs are the
``experiments`` package's."""
