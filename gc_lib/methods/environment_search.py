"""The environment-controlling curricula that search a fixed-length encoding of the scenario
(`gc_lib.genome.encoders`): ``spdl`` (a context distribution moved from easy scenarios towards
the stock distribution, `gc_lib.baselines.spdl`) and ``fpo`` (Bayesian optimisation of a
per-group difficulty, `gc_lib.baselines.fpo`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gc_lib.methods.method import Method

if TYPE_CHECKING:
    from gc_lib.rl.interface import CurriculumRequest, CurriculumResult


class EnvironmentSearch(Method):
    """A curriculum chosen over the encoder's fixed-length contexts (`build`), realised."""

    trains_only = False

    needs = "a fixed-length scenario encoder"

    def build(self, request: CurriculumRequest) -> CurriculumResult:
        """The epoch's curriculum of contexts, not yet realised (each subclass's own).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        raise NotImplementedError

    def curriculum(self, request: CurriculumRequest) -> CurriculumResult:
        """`build`'s curriculum, realised (`gc_lib.ga.stats.with_realised`).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        from gc_lib.ga.stats import with_realised  # here: imports torch (see gc_lib.methods.method)

        return with_realised(self.build(request), request.config.benchmark)


class SPDL(EnvironmentSearch):
    """Self-paced deep RL's context distribution (`gc_lib.baselines.spdl`)."""

    def build(self, request: CurriculumRequest) -> CurriculumResult:
        """SPDL's curriculum (`gc_lib.baselines.spdl.spdl_curriculum`).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        from gc_lib.baselines.spdl import (
            spdl_curriculum,  # here: imports torch (see gc_lib.methods.method)
        )

        return spdl_curriculum(request)


class FPO(EnvironmentSearch):
    """Bayesian optimisation of the training setup (`gc_lib.baselines.fpo`)."""

    def build(self, request: CurriculumRequest) -> CurriculumResult:
        """FPO's curriculum (`gc_lib.baselines.fpo.fpo_curriculum`).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        from gc_lib.baselines.fpo import (
            fpo_curriculum,  # here: imports torch (see gc_lib.methods.method)
        )

        return fpo_curriculum(request)
