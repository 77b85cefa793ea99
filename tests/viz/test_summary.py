"""tmo.summary: short reprs of results, never whole arrays."""

from __future__ import annotations

import tmo
from tmo.summary import SummaryMixin, summary_html, summary_line


def test_summaries_of_a_batch_result() -> None:
    problem = tmo.Problem(tmo.Floor.small(), 6, 20, 50)
    res = tmo.evaluate_batch([tmo.mapping.min_dist(problem)] * 2, n_sims=3, record_positions=True)
    line = summary_line(res)
    assert line.startswith("BatchResult(")
    assert "2 x 3" in line
    assert "array (2, 3, 51, 20)" in line
    assert len(line) < 300
    page = summary_html(res)
    assert page.startswith("<table>")
    assert "throughput" in page

    class Shown(SummaryMixin):
        best_throughput = 1.5
        n_evals = 10

    assert repr(Shown()) == "Shown(best throughput (tasks per timestep): 1.5000, n_evals: 10)"
