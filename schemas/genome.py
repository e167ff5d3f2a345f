"""Scenario genomes: the raw, variable-length gene tape a benchmark draws its scenario from.

A genome is ``(benchmark, seed, genes)``. Every gene is a uniform quantile in ``[0, 1)``; each
scenario draw of a benchmark maps the next gene into its own range (``uniform(a, b)``,
``integers(lo, hi)``, ...). Because any gene is valid at any position, crossover and mutation at
arbitrary cut points always give a valid genome, of a possibly different length. When the genes
run out the benchmark falls back to a generator seeded by ``seed``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictInt,
    ValidationInfo,
    field_validator,
)

from schemas.benchmark import BenchmarkId

MAX_SEED = 2**63 - 1
"""Largest genome seed (seeds are stored as JSON integers and fed to numpy's SeedSequence)."""


def _check_gene(value: object) -> float:
    """Accept a real number in [0, 1); reject bools, strings, NaN and out-of-range values."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"a gene must be a number in [0, 1), got {type(value).__name__} {value!r}")
    gene = float(value)
    if math.isnan(gene) or math.isinf(gene):
        raise ValueError(f"a gene must be a finite number in [0, 1), got {gene}")
    if not 0.0 <= gene < 1.0:
        raise ValueError(f"a gene must lie in [0, 1), got {gene}")
    return gene


Gene = Annotated[float, BeforeValidator(_check_gene)]
"""One gene: a uniform quantile in [0, 1)."""


class Genome(BaseModel):
    """One scenario of a benchmark, replayable exactly.

    Validation names the offending field: a NaN, out-of-range or non-numeric gene fails as
    ``genes.<index>``, an unknown benchmark as ``benchmark``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    benchmark: BenchmarkId = Field(description="Benchmark this scenario belongs to.")
    seed: StrictInt = Field(
        ge=0,
        le=MAX_SEED,
        description="Seeds the fallback scenario stream (draws past the genes) and the "
        "per-step noise stream of the episode.",
    )
    genes: tuple[Gene, ...] = Field(
        default=(),
        description="Uniform quantiles in [0, 1), consumed in order by the benchmark's "
        "scenario draws. Any length >= 0.",
    )

    def __len__(self) -> int:
        return len(self.genes)

    def with_genes(self, genes: tuple[float, ...] | list[float]) -> Genome:
        """A genome of the same benchmark and seed with other genes (validated)."""
        return Genome(benchmark=self.benchmark, seed=self.seed, genes=tuple(genes))

    @classmethod
    def load(cls, path: str | Path) -> Genome:
        """Read and validate one genome from a JSON file."""
        return cls.model_validate_json(Path(path).read_text())

    def save(self, path: str | Path) -> None:
        """Write this genome as JSON."""
        Path(path).write_text(self.model_dump_json(indent=2))


class Curriculum(BaseModel):
    """The scenarios of one training epoch, in the order the agent is to meet them."""

    model_config = ConfigDict(extra="forbid")

    benchmark: BenchmarkId
    epoch: StrictInt = Field(ge=0, description="Epoch (1-based) this curriculum trains.")
    method: str = Field(description="Method that produced it (gc, base, ...).")
    genomes: list[Genome] = Field(description="Scenarios in generation order, as bred.")
    realised: list[Genome] = Field(
        default_factory=list,
        description="The scenario each genome realised when it was found (every draw its "
        "episode made, fallback draws included, unused genes dropped), in the same order. "
        "It replays exactly like the genome; genetic distance is measured on it.",
    )

    @field_validator("realised", mode="after")
    @classmethod
    def _parallel(cls, realised: list[Genome], info: ValidationInfo) -> list[Genome]:
        genomes = info.data.get("genomes")
        if realised and genomes is not None and len(realised) != len(genomes):
            raise ValueError(
                f"{len(realised)} realised scenarios for {len(genomes)} genomes (one each)"
            )
        for i, (genome, real) in enumerate(zip(genomes or [], realised, strict=False)):
            if (real.benchmark, real.seed) != (genome.benchmark, genome.seed):
                raise ValueError(f"realised scenario {i} is not of genome {i}'s benchmark and seed")
        return realised

    @property
    def scenarios(self) -> list[Genome]:
        """What training plays: the realised scenarios (the genomes if not recorded)."""
        return self.realised or self.genomes

    @field_validator("genomes", mode="after")
    @classmethod
    def _same_benchmark(cls, genomes: list[Genome], info: ValidationInfo) -> list[Genome]:
        benchmark = info.data.get("benchmark")
        for i, genome in enumerate(genomes):
            if benchmark is not None and genome.benchmark != benchmark:
                raise ValueError(
                    f"genome {i} is for benchmark {genome.benchmark!r}, "
                    f"the curriculum for {benchmark!r}"
                )
        return genomes

    @classmethod
    def load(cls, path: str | Path) -> Curriculum:
        return cls.model_validate_json(Path(path).read_text())

    def to_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), separators=(",", ":"))


class GenomeFileError(ValueError):
    """A genome file cannot be read or validated (one-line message naming it)."""


def read_genome_file(path: Path, index: int | None = None) -> Genome:
    """A genome from a genome JSON file, or entry ``index`` of a curriculum file."""
    from pydantic import ValidationError

    from schemas.presets import format_validation_error

    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise GenomeFileError(f"genome_file: {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise GenomeFileError(f"genome_file: {path} cannot be read ({error})") from None
    except json.JSONDecodeError as error:
        raise GenomeFileError(
            f"genome_file: {path} is not valid JSON ({error.msg}, line {error.lineno})"
        ) from None
    try:
        if isinstance(data, dict) and "genomes" in data:
            curriculum = Curriculum.model_validate(data)
            if not curriculum.genomes:
                raise GenomeFileError(
                    f"genome_file: {path} is a curriculum of no genomes: nothing to replay"
                )
            if index is None or not 0 <= index < len(curriculum.genomes):
                raise GenomeFileError(
                    f"index: {path} is a curriculum of {len(curriculum.genomes)} genomes; "
                    f"pick one with --index 0..{len(curriculum.genomes) - 1}"
                )
            return curriculum.genomes[index]
        return Genome.model_validate(data)
    except ValidationError as error:
        raise GenomeFileError(f"{path}: {format_validation_error(error)}") from None
