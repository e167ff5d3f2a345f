"""The adversarial baselines: the protagonist trains on random scenarios against a learned
adversary (`gc_lib.baselines.adversarial`, `gc_lib.baselines.adversarial_training`).

- ``rarl``: external forces; ``rararl``: risk-averse protagonist and risk-seeking adversary
  taking turns (SB3 only: its critic ensembles are SB3 PyTorch internals);
- ``pr-mdp``: the adversary's action replaces the protagonist's with probability α;
- ``nr-mdp``: the executed action mixes in α of the adversary's.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from gc_lib.baselines.adversary_spec import AdversarySpec
from gc_lib.methods.method import Method, training_schedule

if TYPE_CHECKING:
    from gc_lib.rl.interface import TrainingRequest
    from schemas.config import RunConfig
    from schemas.results import TrainStats

RISK = "risk-sensitive agents built on SB3's PyTorch critics (gc_lib.baselines.risk)"


class Adversarial(Method):
    """Two agents per run: the protagonist (the reported policy) and its adversary.

    Args:
        id: the method's id.
        summary: what it is, in a few words.
        adversary: how its adversary acts.
    """

    trains_only = False

    needs = "an adversary game (forces, turns)"
    warm_start = False

    def __init__(self, id: str, summary: str, adversary: AdversarySpec) -> None:
        super().__init__(id, summary)
        self.adversary = adversary
        self.sb3_only = RISK if adversary.risk else None

    def initial_checkpoint(self, config: RunConfig, directory: Path) -> None:
        """Write the untrained protagonist and adversary of epoch 0
        (`gc_lib.baselines.adversarial_training.initial_players`).

        Args:
            config: the run's configuration.
            directory: epoch 0's checkpoint directory.
        """
        from gc_lib.baselines.adversarial_training import (
            initial_players,  # here: imports torch (see gc_lib.methods.method)
        )

        initial_players(self.adversary, config, directory)

    def train(self, request: TrainingRequest) -> TrainStats:
        """Train the protagonist against the frozen adversary, then the adversary
        (`gc_lib.baselines.adversarial_training.train_players`).

        Args:
            request: the epoch's request (see `Method.train`).
        """
        from gc_lib.baselines.adversarial_training import (
            train_players,  # here: imports torch (see gc_lib.methods.method)
        )

        config, epoch = request.config, request.epoch
        schedule = training_schedule(config, epoch, request.curriculum)
        return train_players(
            self.adversary,
            config,
            epoch,
            schedule,
            request.previous,
            request.output,
            request.progress,
        )
