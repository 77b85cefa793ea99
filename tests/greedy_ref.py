"""Plain-Python references of SPEC section 6's greedy mappings and section 7's measures, from the spec.

Slow and simple: BFS per chute over the layout, means recomputed from scratch. The native versions must agree.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

import tmo

TIE = 1e-9


def workstation_distance(floor: tmo.Floor) -> list[int]:
    """Per chute: BFS from the chute (made passable) to the nearest workstation; other chutes blocked."""
    rows, cols, layout = floor.rows, floor.cols, floor.layout
    out = []
    for cell in floor.chutes.tolist():
        start = divmod(cell, cols)
        dist = {start: 0}
        queue = deque([start])
        best = None
        while queue:
            r, c = queue.popleft()
            if layout[r][c] == "w":
                best = dist[(r, c)]
                break
            for nr, nc in ((r, c + 1), (r - 1, c), (r, c - 1), (r + 1, c)):
                if 0 <= nr < rows and 0 <= nc < cols and (nr, nc) not in dist and layout[nr][nc] in ".ew":
                    dist[(nr, nc)] = dist[(r, c)] + 1
                    queue.append((nr, nc))
        assert best is not None
        out.append(best)
    return out


def _order_and_wanted(problem: tmo.Problem) -> tuple[list[int], list[int]]:
    v = problem.weights.tolist()
    order = sorted(range(len(v)), key=lambda j: -v[j])  # stable: ties by index
    m = problem.n_chutes
    return order, [math.floor(x * m) + 1 for x in v]


def min_dist(problem: tmo.Problem) -> list[int]:
    m, n = problem.n_chutes, problem.n_destinations
    dist = workstation_distance(problem.floor)
    chutes = sorted(range(m), key=lambda i: (dist[i], i))
    order, want = _order_and_wanted(problem)
    theta = [-1] * m
    nxt = 0
    for k, d in enumerate(order):
        got = 0
        while got < want[d] and m - nxt > n - k - 1:
            theta[chutes[nxt]] = d
            nxt += 1
            got += 1
    assert -1 not in theta
    return theta


def _pick(free: list[int], score: list[float], largest: bool) -> int:
    best = max(score) if largest else min(score)
    tol = TIE * max(abs(best), 1.0)
    return next(i for i, s in zip(free, score, strict=True) if abs(s - best) <= tol)


def cluster(problem: tmo.Problem) -> list[int]:
    m, n = problem.n_chutes, problem.n_destinations
    pos = [divmod(int(c), problem.floor.cols) for c in problem.floor.chutes]
    order, want = _order_and_wanted(problem)
    theta = [-1] * m
    centroids: list[tuple[float, float]] = []
    remaining = m
    for k, d in enumerate(order):
        m_a = min(want[d], max(remaining - (n - k - 1), 0))
        free = [i for i in range(m) if theta[i] == -1]
        if k == 0:
            first = free[0]
        else:
            score = [float(np.mean([math.dist(pos[i], c) for c in centroids])) for i in free]
            first = _pick(free, score, largest=True)
        chosen = [first]
        theta[first] = d
        while len(chosen) < m_a:
            free = [i for i in range(m) if theta[i] == -1]
            score = [float(np.mean([math.dist(pos[i], pos[j]) for j in chosen])) for i in free]
            i = _pick(free, score, largest=False)
            theta[i] = d
            chosen.append(i)
        remaining -= len(chosen)
        centroids.append(
            (sum(pos[i][0] for i in chosen) / len(chosen), sum(pos[i][1] for i in chosen) / len(chosen))
        )
    assert -1 not in theta
    return theta


def measures(theta: np.ndarray, problem: tmo.Problem, top: list[int]) -> tuple[float, float]:
    """(AMDW, ACD) over all chutes of the destinations `top`."""
    dist = workstation_distance(problem.floor)
    pos = np.array([divmod(int(c), problem.floor.cols) for c in problem.floor.chutes], dtype=float)
    d_all: list[float] = []
    c_all: list[float] = []
    for j in top:
        idx = np.flatnonzero(theta == j)
        centroid = pos[idx].mean(axis=0)
        d_all += [dist[i] for i in idx]
        c_all += np.linalg.norm(pos[idx] - centroid, axis=1).tolist()
    return float(np.mean(d_all)), float(np.mean(c_all))
