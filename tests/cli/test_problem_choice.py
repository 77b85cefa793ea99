"""The problem options as one value: ``tmo.cli.common.ProblemChoice``."""

from __future__ import annotations

from pathlib import Path

import click
import pytest

import tmo
from tmo.cli.common import PROBLEM_PARAMS, ProblemChoice, problem_options


def test_defaults_build_the_small_floor_problem() -> None:
    choice = ProblemChoice()
    assert choice.small
    problem = choice.build()
    fl = tmo.Floor.small()
    assert problem.floor.name == fl.name
    assert problem.n_destinations == max(2, fl.n_chutes // 3)
    assert problem.n_agents == max(1, fl.n_traversable // 6)
    assert problem.horizon == 1000


def test_a_setup_with_overrides() -> None:
    problem = ProblemChoice(setup=2, preset="published", agents=50, horizon=300).build()
    want = tmo.Problem.setup(2, "published")
    assert (problem.n_chutes, problem.n_destinations) == (want.n_chutes, want.n_destinations)
    assert (problem.n_agents, problem.horizon) == (50, 300)
    assert not ProblemChoice(setup=2).small


@pytest.mark.parametrize(
    ("choice", "message"),
    [
        (ProblemChoice(setup=1, floor=Path("x.map")), "give --setup or --floor, not both"),
        (ProblemChoice(setup=1, destinations=5), "--destinations is fixed by --setup"),
    ],
)
def test_contradictions_are_usage_errors(choice: ProblemChoice, message: str) -> None:
    with pytest.raises(click.UsageError, match=message):
        choice.build()


def test_of_reads_a_commands_parameters() -> None:
    params: dict[str, object] = dict.fromkeys(PROBLEM_PARAMS) | {"preset": "paper", "setup": 3, "seed": 7}
    assert ProblemChoice.of(params) == ProblemChoice(setup=3)


def test_the_decorator_hands_the_command_one_choice() -> None:
    seen: list[ProblemChoice] = []

    @click.command()
    @problem_options
    def cmd(choice: ProblemChoice) -> None:
        seen.append(choice)

    cmd.main(["--setup", "4", "--horizon", "10", "--preset", "published"], standalone_mode=False)
    assert seen == [ProblemChoice(setup=4, preset="published", horizon=10)]
