"""How an adversarial method's adversary acts: the data of one method (no simulator needed
to read it; the game itself is `gc_lib.baselines.adversarial`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

AdversaryKind = Literal["force", "probabilistic", "noisy", "turns"]


@dataclass(frozen=True)
class AdversarySpec:
    """How an adversarial method's adversary acts."""

    kind: AdversaryKind
    default_alpha: float
    """The value the paper selected in its hyper-parameter search."""
    risk: bool = False
    """Risk-sensitive players over a critic ensemble (RARARL, `gc_lib.baselines.risk`)."""
