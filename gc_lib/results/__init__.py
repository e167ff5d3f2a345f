"""What runs leave behind and what is made of it: the run directory (`run_store`, the only
owner of its layout), policies loaded from it (`policy_source`), tables and plots
(`reporting`, `comparison`, `comparison_report`, `curriculum_map`), the failure archive
(`failure_archive`) and the promotion gate (`promotion`)."""
