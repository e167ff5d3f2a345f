"""``python -m flows.cli``: the same as ``gcurriculum``."""

from flows.cli import main

main()
