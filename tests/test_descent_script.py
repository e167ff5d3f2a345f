"""docs/results/lunar-lander-paper40/descent.py reads an episode's touchdown from its
observations: the first step a leg touches the ground and the downward speed just before."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gc_lib.rl.replay import replay_genome
from gc_lib.rl.scenarios import ScenarioSampler
from tests.scripts import load_script

SCRIPT = Path(__file__).parents[1] / "docs/results/lunar-lander-paper40/descent.py"
descent = load_script(SCRIPT, "docs_results_descent")


def test_the_speed_unit_is_gymnasiums_world_units_per_second() -> None:
    # the observation's vy is vel.y * (VIEWPORT_H / SCALE / 2) / FPS = vel.y * (400 / 30 / 2) / 50
    assert descent.SPEED == 7.5


def test_a_landing_touches_down_at_its_first_leg_contact(lander_heuristic) -> None:
    genome = ScenarioSampler("lunar-lander").random(np.random.default_rng(0))
    replay = replay_genome(genome, lander_heuristic)
    assert replay.outcome == "landed"
    read = descent.touchdown(replay)
    legs = replay.observations[:, 6:8].max(axis=1)
    step = read["touchdown_step"]
    assert legs[step] > 0 and not legs[:step].any()
    assert read["touchdown_speed"] == round(-7.5 * float(replay.observations[step - 1, 3]), 4)
    assert 0 < read["touchdown_speed"] < 2  # a landing, not a drop
    fastest = -7.5 * replay.observations[:step, 3].min()
    assert read["peak_speed"] == round(float(fastest), 4) >= read["touchdown_speed"]
    assert read["length"] == len(replay.rewards) > step
    assert read["failure_in_flight"] == (replay.scenario["failure_step"] < step)
    assert read["motor"] == replay.scenario["failure_motor"]


def test_an_episode_that_never_touches_down_has_its_failure_in_flight(lander_heuristic) -> None:
    genome = ScenarioSampler("lunar-lander").random(np.random.default_rng(0))
    replay = replay_genome(genome, lander_heuristic, max_episode_steps=20)  # still falling
    read = descent.touchdown(replay)
    assert (read["touchdown_step"], read["touchdown_speed"]) == (None, None)
    assert read["peak_speed"] == round(float(-7.5 * replay.observations[:, 3].min()), 4)
    assert read["failure_in_flight"] and read["outcome"] == "timeout"
