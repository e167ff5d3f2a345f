"""``python -m gcurriculum``: the same as ``gcurriculum``."""

from gcurriculum import main

main()
