"""A hand-checkable reference for one robot shuttling between a workstation and one endpoint (SPEC section 4).

On floors where every chute of the mapping is served by a single endpoint one move away from the single
workstation, a lone robot finishes exactly one task per step (pick-up, drop, pick-up, ...), so chute closing,
reopening, recirculation and the counters can be computed by hand. One package destination (0) and
recirculation (the last destination); no noise, so closed times are exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class _Chute:
    closed_time: int
    recirculation: bool
    count: int = 0
    open: bool = True
    closed_for: int = 0


@dataclass
class Shuttle:
    """The reference model.

    Attributes:
        theta: Destination of each chute (0 = the package destination, 1 = recirculation).
        closed_times: Closed time S of each chute.
        capacity: N_p.
        horizon: T.
        reserve: ``reserve_on_assignment``.
    """

    theta: list[int]
    closed_times: list[int]
    capacity: int
    horizon: int
    reserve: bool = False
    counts: dict[str, int] = field(default_factory=dict)

    def run(self, starts_on_workstation: bool) -> dict[str, int]:
        """Simulates and returns the five raw counts of a BatchResult."""
        chutes = [_Chute(s, d == 1) for d, s in zip(self.theta, self.closed_times, strict=True)]
        c = {"pickups": 0, "sorted": 0, "recirculated": 0, "closures": 0, "closed_chute_steps": 0}
        queue: list[int] = []

        def new_drop() -> int:
            if queue:
                queue.pop(0)
            # candidates: the open chutes of destination 0 in ascending index (all at the same cost), else
            # the recirculation chutes
            chosen = next((i for i, ch in enumerate(chutes) if not ch.recirculation and ch.open), None)
            if chosen is None:
                chosen = next(i for i, ch in enumerate(chutes) if ch.recirculation)
            if self.reserve:
                chutes[chosen].count += 1
            return chosen

        task: tuple[str, int] = ("drop", new_drop()) if starts_on_workstation else ("pickup", -1)
        for t in range(self.horizon):
            kind, chute = task
            if kind == "pickup":
                c["pickups"] += 1
            else:
                if not self.reserve:
                    chutes[chute].count += 1
                if chutes[chute].recirculation:
                    c["recirculated"] += 1
                    queue.append(0)
                else:
                    c["sorted"] += 1
            for ch in chutes:
                if not ch.open:
                    ch.closed_for += 1
                    if ch.closed_for >= ch.closed_time:
                        ch.open, ch.count = True, 0
                elif not ch.recirculation and ch.count >= self.capacity:
                    c["closures"] += 1
                    c["closed_chute_steps"] += min(ch.closed_time, self.horizon - t)
                    if ch.closed_time == 0:
                        ch.count = 0
                    else:
                        ch.open, ch.closed_for = False, 0
            task = ("drop", new_drop()) if kind == "pickup" else ("pickup", -1)
        return c


def _distances(layout: list[str], target: int) -> dict[int, int]:
    """BFS distances to `target` over the traversable cells."""
    rows, cols = len(layout), len(layout[0])
    flat = "".join(layout)
    dist = {target: 0}
    frontier = [target]
    while frontier:
        nxt = []
        for v in frontier:
            r, c = divmod(v, cols)
            for rr, cc in ((r, c - 1), (r, c + 1), (r + 1, c), (r - 1, c)):
                n = rr * cols + cc
                if 0 <= rr < rows and 0 <= cc < cols and flat[n] in ".ew" and n not in dist:
                    dist[n] = dist[v] + 1
                    nxt.append(n)
        frontier = nxt
    return dist


def lone_robot(
    layout: list[str], start: int, horizon: int, drop_candidates: list[int]
) -> tuple[list[int], int, int]:
    """The path of a single robot that always carries packages of one destination to the given endpoints.

    Target assignment with nobody else on the floor is "nearest target, ties to the first candidate"
    (workstations in ascending id, endpoints in the given order); PIBT with one robot moves to the first
    closer neighbour in west, east, south, north order. Returns the cells at t = 0..T and the pick-up and
    drop counts.
    """
    cols = len(layout[0])
    flat = "".join(layout)
    workstations = [i for i, ch in enumerate(flat) if ch == "w"]
    tables = {t: _distances(layout, t) for t in set(workstations) | set(drop_candidates)}

    def nearest(v: int, candidates: list[int]) -> int:
        return min(candidates, key=lambda g: tables[g][v])  # min keeps the first of equal keys

    pos = start
    carrying = flat[start] == "w"
    goal = nearest(pos, drop_candidates) if carrying else nearest(pos, workstations)
    path, pickups, drops = [pos], 0, 0
    for _ in range(horizon):
        d = tables[goal]
        if pos != goal:
            r, c = divmod(pos, cols)
            steps = [(r, c - 1), (r, c + 1), (r + 1, c), (r - 1, c)]
            pos = next(
                rr * cols + cc
                for rr, cc in steps
                if 0 <= cc < cols and rr * cols + cc in d and d[rr * cols + cc] == d[pos] - 1
            )
        path.append(pos)
        if pos == goal:
            if carrying:
                drops += 1
                goal = nearest(pos, workstations)
            else:
                pickups += 1
                goal = nearest(pos, drop_candidates)
            carrying = not carrying
    return path, pickups, drops
