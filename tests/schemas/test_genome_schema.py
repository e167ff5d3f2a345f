"""Genome validation names the bad field; JSON round trips are exact."""

from __future__ import annotations

import json
import math

import pytest
from pydantic import ValidationError

from schemas import Curriculum, Genome


def _error(**kwargs: object) -> tuple[tuple, str]:
    with pytest.raises(ValidationError) as info:
        Genome(**kwargs)
    first = info.value.errors()[0]
    return first["loc"], first["msg"]


def test_valid_genome_round_trips_exactly_through_json() -> None:
    genes = (0.0, 0.1, 1 / 3, math.nextafter(1.0, 0.0))
    genome = Genome(benchmark="lunar-lander", seed=2**62 + 5, genes=genes)
    again = Genome.model_validate_json(genome.model_dump_json())
    assert again == genome
    assert again.genes == genes  # bit-exact floats


@pytest.mark.parametrize(
    ("kwargs", "loc", "fragment"),
    [
        ({"genes": [0.2, float("nan")]}, ("genes", 1), "finite"),
        ({"genes": [0.5, 1.0]}, ("genes", 1), "[0, 1)"),
        ({"genes": [-0.1]}, ("genes", 0), "[0, 1)"),
        ({"genes": [float("inf")]}, ("genes", 0), "finite"),
        ({"genes": ["0.3"]}, ("genes", 0), "got str"),
        ({"genes": [True]}, ("genes", 0), "got bool"),
        ({"seed": -1}, ("seed",), "greater than or equal to 0"),
        ({"seed": 2**63}, ("seed",), "less than or equal"),
        ({"seed": 1.5}, ("seed",), "valid integer"),
        ({"benchmark": "pong"}, ("benchmark",), "lunar-lander"),
        ({"colour": "red"}, ("colour",), "Extra inputs"),
    ],
)
def test_invalid_genome_names_the_field(kwargs: dict, loc: tuple, fragment: str) -> None:
    base = {"benchmark": "lunar-lander", "seed": 1, "genes": [0.5]}
    got_loc, msg = _error(**{**base, **kwargs})
    assert got_loc == loc
    assert fragment in msg


def test_nan_in_json_file_is_rejected() -> None:
    text = '{"benchmark": "lunar-lander", "seed": 3, "genes": [0.1, NaN]}'
    with pytest.raises(ValidationError) as info:
        Genome.model_validate(json.loads(text))
    assert info.value.errors()[0]["loc"] == ("genes", 1)


def test_empty_genome_is_valid_and_zero_length() -> None:
    assert len(Genome(benchmark="lunar-lander", seed=0)) == 0


def test_genome_is_immutable() -> None:
    genome = Genome(benchmark="lunar-lander", seed=0, genes=[0.5])
    with pytest.raises(ValidationError):
        genome.seed = 3  # type: ignore[misc]


def test_curriculum_rejects_genome_of_other_benchmark_naming_it() -> None:
    good = Genome(benchmark="lunar-lander", seed=0)
    curriculum = Curriculum(benchmark="lunar-lander", epoch=1, method="gc", genomes=[good, good])
    assert Curriculum.model_validate_json(curriculum.to_json()) == curriculum
    with pytest.raises(ValidationError) as info:
        Curriculum.model_validate(
            {"benchmark": "lunar-lander", "epoch": 1, "method": "gc", "genomes": [{"seed": 1}]}
        )
    assert info.value.errors()[0]["loc"] == ("genomes", 0, "benchmark")


def test_curriculum_realised_scenarios_are_one_per_genome() -> None:
    a = Genome(benchmark="lunar-lander", seed=1, genes=(0.5,))
    b = Genome(benchmark="lunar-lander", seed=2)
    realised_a = a.with_genes((0.5, 0.25))
    curriculum = Curriculum(
        benchmark="lunar-lander", epoch=1, method="gc", genomes=[a, b], realised=[realised_a, b]
    )
    assert curriculum.scenarios == [realised_a, b]
    assert Curriculum(benchmark="lunar-lander", epoch=1, method="gc", genomes=[a]).scenarios == [a]
    with pytest.raises(ValidationError, match="1 realised scenarios for 2 genomes"):
        Curriculum(
            benchmark="lunar-lander", epoch=1, method="gc", genomes=[a, b], realised=[realised_a]
        )
    with pytest.raises(ValidationError, match="realised scenario 1 is not of genome 1"):
        Curriculum(benchmark="lunar-lander", epoch=1, method="gc", genomes=[a, b], realised=[a, a])
