"""``poet``: evolving (environment, agent) pairs, reporting the best agent
(`gc_lib.baselines.poet`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gc_lib.methods.method import Method

if TYPE_CHECKING:
    from gc_lib.rl.interface import CurriculumRequest, CurriculumResult, TrainingRequest
    from schemas.results import TrainStats


class POET(Method):
    """Several agents, each on its own evolving environment."""

    trains_only = False

    needs = "a fixed-length scenario encoder"
    warm_start = False

    def curriculum(self, request: CurriculumRequest) -> CurriculumResult:
        """The evolved pairs' scenarios, realised (`gc_lib.baselines.poet.poet_curriculum`).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        from gc_lib.baselines.poet import (
            poet_curriculum,  # here: imports torch (see gc_lib.methods.method)
        )
        from gc_lib.ga.stats import with_realised

        return with_realised(poet_curriculum(request), request.config.benchmark)

    def train(self, request: TrainingRequest) -> TrainStats:
        """Train every pair's agent (`gc_lib.baselines.poet.poet_trainer`).

        Args:
            request: the epoch's request (see `Method.train`).
        """
        from gc_lib.baselines.poet import (
            poet_trainer,  # here: imports torch (see gc_lib.methods.method)
        )

        return poet_trainer(request)
