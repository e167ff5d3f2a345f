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
        from gc_lib.baselines.poet import (
            poet_curriculum,  # here: imports torch (see gc_lib.methods.method)
        )
        from gc_lib.ga.stats import with_realised

        return with_realised(poet_curriculum(request), request.config.benchmark)

    def train(self, request: TrainingRequest) -> TrainStats:
        from gc_lib.baselines.poet import (
            poet_trainer,  # here: imports torch (see gc_lib.methods.method)
        )

        return poet_trainer(request)
