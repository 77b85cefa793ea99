"""The native module of tmo: the thin PyO3 layer over the Rust core ``tmo-core``.

Functions here only convert and check inputs, release the GIL, call the core and convert outputs. The public
API is the :mod:`tmo` package, which re-exports these classes and wraps :func:`evaluate_batch`. Every member
carries its docstring at run time, where ``help`` shows it, and in the type stub ``tmo/_core.pyi``, which adds
the types.

Cell ids are ``row * cols + col`` with row 0 the first layout string. Chute *indices* are positions in
:attr:`Floor.chutes` (ascending cell id). Destinations are ``0..N-1`` by descending volume, ``N-1`` being
recirculation.
"""

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any, ClassVar, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Floor",
    "Problem",
    "SimConfig",
    "__version__",
    "check_positions",
    "chute_workstation_distance",
    "destination_spreads",
    "evaluate_batch",
    "greedy_cluster",
    "greedy_min_dist",
    "load_floor",
    "mapping_violations",
    "measures_batch",
    "repair_batch",
    "seven_two_one",
    "trace_simulation",
    "volume_bounds",
]

#: Version of the native module (the ``tmo-py`` crate), e.g. ``"0.1.0"``.
__version__: str

@final
class Floor:
    """A validated sortation floor: a grid of cells plus its chutes, their endpoints and the workstations.

    Cell characters: ``.`` floor, ``e`` endpoint (drop-off beside a chute), ``w`` workstation (pick-up),
    ``@`` chute, ``T`` obstacle; only ``.``, ``e`` and ``w`` are traversable. A floor is valid when it has at
    least one workstation and one chute, every chute has an ``e`` 4-neighbour, and all traversable cells are
    connected. A map in the League of Robot Runners' letters (``@`` and ``T`` obstacles, ``S`` and ``E``, no
    chute letter) is read with ``reading="lorr"`` and its chutes named (:meth:`from_layout`,
    :func:`load_floor`); the floor read is in tmo's letters.

    Floors are immutable, compare equal when their names and layouts are equal, hash accordingly and pickle by
    layout. There is no constructor: use :meth:`from_layout`, :meth:`from_json`, :meth:`generate`,
    :meth:`study`, :meth:`small` or :func:`load_floor`.

    Example:
        >>> rows = ("w....", ".e.e.", "e@e@e", ".e.e.", "....w")
        >>> f = Floor.from_layout(rows, name="tiny")
        >>> f.chutes.tolist(), f.endpoints_of(0)
        ([11, 13], [12, 6, 10, 16])
    """

    @staticmethod
    def from_layout(
        layout: Sequence[str],
        name: str = "floor",
        *,
        reading: str = "tmo",
        chutes: str | Sequence[int | Sequence[int]] | None = None,
        workstation_letter: str | None = None,
    ) -> Floor:
        """Parses and validates a floor from its row strings.

        Args:
            layout: One string per row, all of the same length, written with ``. e w @ T`` (tmo's reading) or
                with ``. @ T S E`` (the LoRR reading).
            name: Name of the floor.
            reading: ``"tmo"`` (the default: ``@`` marks the chutes) or ``"lorr"``: the League of Robot
                Runners' Start-Kit and PlanViz letters, ``@`` and ``T`` obstacles, ``S`` workstations, ``E``
                endpoints, ``.`` free, and the chutes named by ``chutes``.
            chutes: With ``reading="lorr"``, and required there: which obstacles are chutes,
                ``"obstacles-next-to-endpoints"`` (every ``@`` or ``T`` with an endpoint among its
                4-neighbours) or a list of cells, each a cell id (``row * cols + col``) or a ``(row, column)``
                pair, in any order.
            workstation_letter: With ``reading="lorr"`` only, ``"S"`` (the default) or ``"E"``: the letter of
                the workstations; the other letter marks the endpoints.

        Returns:
            The floor, in tmo's letters.

        Raises:
            FloorError: On an empty layout, ragged rows, an unknown character, no workstation, no chute, a
                chute without endpoint, a disconnected floor or a path from a target longer than 65,534 steps;
                the message names the cell and the fix, in the letters of the reading.
            ConfigError: If the floor's distance tables would need more memory than tmo's budget (2048 MiB
                unless the environment variable ``TMO_MEMORY_BUDGET_MB`` gives another; the message gives
                the need), or if ``reading``, ``chutes`` or ``workstation_letter`` is not one of the above.
        """

    @staticmethod
    def from_json(text: str, name: str = "floor") -> Floor:
        """Parses a floor from the study's JSON format.

        The object needs ``layout`` (a list of row strings); ``name`` (default: ``name``), ``n_row`` and
        ``n_col`` are used when present (the sizes are checked against the layout); other keys are ignored.

        Args:
            text: The JSON text.
            name: Name used in error messages, and for the floor when the JSON has no ``name``.

        Returns:
            The floor.

        Raises:
            FloorError: On invalid JSON, a missing or malformed ``layout``, sizes that disagree with the
                layout, or an invalid floor (see :meth:`from_layout`).
        """

    @staticmethod
    def study(k: int) -> Floor:
        """The generated floor of the study's setup ``k``.

        Args:
            k: Setup number: 1 (33x57, 253 chutes), 2 (33x57, 105 chutes), 3 (50x86, 703 chutes) or 4
                (50x86, 325 chutes). Each is identical cell for cell to the study's published floor.

        Returns:
            The floor, named like the study's file (e.g. ``"sortation_33_57"``).

        Raises:
            ConfigError: If ``k`` is not 1-4.
        """

    @staticmethod
    def small() -> Floor:
        """A small dense floor for fast tests and demos (``"sortation_small"``, 17x23 cells, 40 chutes).

        Returns:
            The floor.
        """

    @staticmethod
    def generate(
        rows: int,
        cols: int,
        *,
        pitch: int = 2,
        name: str | None = None,
        margin: int = 6,
        chute_rows: int | None = None,
        chute_cols: int | None = None,
        corner: int = 4,
        ws_offset: int = 5,
        ws_spacing: int = 6,
    ) -> Floor:
        """Generates a sortation floor in the study's pattern.

        ``corner x corner`` obstacle blocks in the four corners; workstations every ``ws_spacing`` cells along
        the bottom row and the left column from ``ws_offset`` on, and at the 180-degree rotations of those
        positions on the top row and the right column; a rectangular block of chutes whose first chute is at
        (``margin``, ``margin``), spaced ``pitch`` apart, every 4-neighbour of a chute an endpoint. The
        defaults are the study's conventions: ``Floor.generate(33, 57)`` has the layout of :meth:`study`
        ``(1)`` (but is named ``"sortation_33_57_p2"``).

        Args:
            rows: Grid rows.
            cols: Grid columns.
            pitch: Distance between neighbouring chutes (2 = dense, 3 = sparse; at least 2).
            name: Floor name (default ``"sortation_{rows}_{cols}_p{pitch}"``).
            margin: Row and column of the first chute, and the free margin kept at the far edges (at least 1).
            chute_rows: Rows of chutes (default: as many as fit).
            chute_cols: Columns of chutes (default: as many as fit).
            corner: Side of the corner obstacle blocks (0 = none).
            ws_offset: Position of the first workstation along the bottom row and the left column.
            ws_spacing: Spacing of the workstations along the sides (at least 1).

        Returns:
            The floor.

        Raises:
            ConfigError: If a parameter does not fit the floor (the message names it), or the floor's tables
                would need more memory than tmo's budget (see :meth:`from_layout`).
            FloorError: If the generated grid is not a valid floor.
        """

    @property
    def name(self) -> str:
        """Name of the floor."""

    @property
    def rows(self) -> int:
        """Number of rows."""

    @property
    def cols(self) -> int:
        """Number of columns."""

    @property
    def layout(self) -> list[str]:
        """The row strings (``rows`` strings of ``cols`` characters)."""

    @property
    def n_chutes(self) -> int:
        """Number of chutes M."""

    @property
    def chutes(self) -> NDArray[np.int64]:
        """Chute cell ids in chute-index order (ascending id), shape ``[M]``."""

    @property
    def workstations(self) -> NDArray[np.int64]:
        """Workstation cell ids, ascending, shape ``[W]``."""

    @property
    def endpoints(self) -> NDArray[np.int64]:
        """Cell ids of every endpoint beside some chute, ascending (an endpoint shared by two chutes once)."""

    @property
    def n_traversable(self) -> int:
        """Number of traversable cells (``.``, ``e``, ``w``): the most robots the floor can hold."""

    def endpoints_of(self, chute: int) -> list[int]:
        """The endpoint cell ids of a chute, in east, north, west, south order.

        Args:
            chute: Chute index (position in :attr:`chutes`).

        Returns:
            The chute's ``e`` 4-neighbours (1 to 4 cell ids).

        Raises:
            IndexError: If ``chute`` is not in ``0..M-1``.
        """

    def chute_index(self, cell: int) -> int | None:
        """The chute index of a cell id.

        Args:
            cell: A cell id.

        Returns:
            Its position in :attr:`chutes`, or None if the cell is not a chute.
        """

    def coords(self, cell: int) -> tuple[int, int]:
        """The ``(row, col)`` of a cell id.

        Args:
            cell: A cell id in ``0..rows*cols-1``.

        Returns:
            Row and column.

        Raises:
            IndexError: If the cell is outside the floor.
        """

    def distance(self, cell: int, target: int) -> int | None:
        """Shortest-path length (in moves) from a cell to a target cell, from the floor's distance tables.

        Args:
            cell: Any cell id.
            target: A workstation or chute endpoint.

        Returns:
            The distance, or None if ``cell`` cannot reach ``target`` (e.g. it is a chute or an obstacle).

        Raises:
            IndexError: If a cell id is outside the floor.
            ValueError: If ``target`` is not a workstation or endpoint.
        """

    def to_json(self) -> str:
        """The floor in the study's JSON format.

        Keys ``name``, ``n_row``, ``n_col``, ``n_endpoint`` (the count of ``e`` cells; reading ignores it) and
        ``layout``.
        """

    def to_movingai(self, letters: str = "tmo") -> str:
        """The floor as a MovingAI ``.map`` text.

        Args:
            letters: ``"tmo"`` writes tmo's cell letters (``. e w @ T``); ``"lorr"`` the League of Robot
                Runners' Start-Kit and PlanViz letters (workstations ``S``, endpoints ``E``, ``. @ T`` kept).
                :func:`load_floor` reads both back unchanged.

        Raises:
            ValueError: If ``letters`` is neither.
        """

    def table_bytes(self) -> int:
        """Bytes the floor's distance tables hold once built, from its numbers of cells and targets.

        Nothing is built: the figure is what the tables will hold.
        """

    def __eq__(self, value: object, /) -> bool: ...
    def __hash__(self) -> int: ...

@final
class SimConfig:
    """Parameters of the simulator; the defaults are the preset ``"paper"`` (the study's values).

    All fields are keyword-only and validated; a config is immutable (use :meth:`replace`), compares by value
    and pickles.

    Args:
        alpha: Congestion weight of target assignment: a robot picks the target minimising
            ``L(v, g) + alpha * N_r(g)``.
        chute_capacity: N_p, the package count at which a chute closes (at least 1).
        closed_base: Closed time ``s(x) = closed_coef * x**2 + closed_base`` (plus noise), ``x`` the spread of
            the chute's destination (mean distance of its chutes from their centroid).
        closed_coef: See ``closed_base``.
        closed_noise_mean: Mean of the exponential noise added to each drawn closed time (0 = none).
        legacy_weights: Use the study code's legacy 7:2:1 weights when a problem is given no weights.
        legacy_recirculation: A recirculated package of destination ``d >= 1`` comes back as destination 1.
        weight_noise_sigma: Standard deviation of the Gaussian noise added to the weights before every
            task-generation pass (0 = none).
        reserve_on_assignment: Count a package toward its chute's capacity when the drop is assigned, not when
            it happens.

    Raises:
        ConfigError: If a float is negative or not finite, or ``chute_capacity`` is 0.
    """

    def __new__(
        cls,
        *,
        alpha: float = 8.0,
        chute_capacity: int = 50,
        closed_base: float = 50.0,
        closed_coef: float = 2.0,
        closed_noise_mean: float = 100.0,
        legacy_weights: bool = False,
        legacy_recirculation: bool = False,
        weight_noise_sigma: float = 0.0,
        reserve_on_assignment: bool = False,
    ) -> SimConfig: ...
    @staticmethod
    def preset(name: str) -> SimConfig:
        """A named preset.

        Args:
            name: ``"paper"`` (the defaults), ``"published"`` (legacy weights and legacy recirculation) or
                ``"public-simulator"`` (also a fixed 50-step closure and weight noise 0.01).

        Returns:
            The configuration.

        Raises:
            ConfigError: If the name is unknown.
        """

    @staticmethod
    def presets() -> list[str]:
        """Names accepted by :meth:`preset`."""

    @property
    def alpha(self) -> float:
        """Congestion weight of target assignment."""

    @property
    def chute_capacity(self) -> int:
        """N_p: packages after which a chute closes."""

    @property
    def closed_base(self) -> float:
        """Constant term of the closed time."""

    @property
    def closed_coef(self) -> float:
        """Coefficient of the squared destination spread in the closed time."""

    @property
    def closed_noise_mean(self) -> float:
        """Mean of the exponential closed-time noise."""

    @property
    def legacy_weights(self) -> bool:
        """Whether problems built without weights use the legacy 7:2:1 weights."""

    @property
    def legacy_recirculation(self) -> bool:
        """Whether recirculated packages of destinations ``>= 1`` come back as destination 1."""

    @property
    def weight_noise_sigma(self) -> float:
        """Standard deviation of the weight noise."""

    @property
    def reserve_on_assignment(self) -> bool:
        """Whether packages count toward chute capacity at assignment."""

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (the keyword arguments that rebuild this config)."""

    def replace(self, **changes: Any) -> SimConfig:
        """A copy with some fields changed.

        Args:
            **changes: New field values by name.

        Returns:
            The new, validated configuration.

        Raises:
            TypeError: If a name is not a field.
            ConfigError: If a new value is invalid.
        """

    def __eq__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Problem:
    """A task-mapping problem: a floor, N destinations, N_a robots, a horizon T, weights and a configuration.

    Args:
        floor: The floor (its chutes are the M chutes to map).
        n_destinations: N, recirculation included (``2 <= N <= M``).
        n_agents: Robots N_a (``1 <= N_a <=`` :attr:`Floor.n_traversable`).
        horizon: Timesteps T of a simulation.
        weights: ``[N]`` destination weights (any sequence of numbers), recirculation last (any scale;
            normalised over all N entries). Default: the 7:2:1 weights, legacy if ``config.legacy_weights``.
        config: Simulator parameters (default: ``SimConfig()``).
        disabled: Chutes out of service (chute indices): their mapping entry is ``-1``; no robot goes there.
        pinned: ``{chute: destination}``: chutes whose destination every valid mapping keeps.
        scenarios: Volume scenarios ``(name, probability, weights[N])`` the problem is evaluated under (see
            :func:`tmo.evaluate_batch`); probabilities of any positive scale, normalised to sum 1.
        destination_codes: The names a floor team gives the destinations (``LON``, ``Leeds 2``): N strings in
            destination order, recirculation last, or None (an empty list too) for none. A code is non-empty,
            without leading or trailing spaces, unique (case-sensitive) and never a whole number (``7`` reads
            as destination index 7: write ``D7``). They only name destinations (:attr:`destination_codes`).

    Raises:
        ConfigError: For a bad N, too many or zero robots, a zero horizon, weights of the wrong length or with
            negative, NaN or infinite entries, all-zero package weights, chute rules that do not fit the floor
            (an unknown chute, a chute listed twice or both pinned and disabled, fewer chutes in service than
            destinations), bad scenarios or destination codes that break the rules or are not N.
    """

    def __new__(
        cls,
        floor: Floor,
        n_destinations: int,
        n_agents: int,
        horizon: int = 5000,
        weights: Sequence[float] | NDArray[np.floating[Any]] | NDArray[np.integer[Any]] | None = None,
        config: SimConfig | None = None,
        disabled: Sequence[int] | None = None,
        pinned: Mapping[int, int] | None = None,
        scenarios: Sequence[tuple[str, float, Sequence[float] | NDArray[np.floating[Any]]]] | None = None,
        *,
        destination_codes: Sequence[str] | None = None,
    ) -> Problem: ...
    @staticmethod
    def setup(k: int, preset: str = "paper") -> Problem:
        """The study's setup ``k``: its floor, N, N_a, the 7:2:1 weights and T = 5000.

        Args:
            k: Setup 1 (N = 100, N_a = 600), 2 (42, 600), 3 (300, 1200) or 4 (139, 1200).
            preset: A :meth:`SimConfig.preset` name; ``"published"`` and ``"public-simulator"`` use the legacy
                weights.

        Returns:
            The problem.

        Raises:
            ConfigError: For an unknown setup or preset.
        """

    @property
    def floor(self) -> Floor:
        """The floor."""

    @property
    def n_destinations(self) -> int:
        """N, recirculation (destination ``N-1``) included."""

    @property
    def n_chutes(self) -> int:
        """M, the floor's number of chutes."""

    @property
    def n_agents(self) -> int:
        """Robots N_a."""

    @property
    def horizon(self) -> int:
        """Timesteps T of a simulation."""

    @property
    def weights(self) -> NDArray[np.float64]:
        """``[N]`` destination weights normalised over all N entries (the volume).

        Packages are drawn from entries ``0..N-2`` (renormalised); entry ``N-1`` is recirculation.
        """

    @property
    def config(self) -> SimConfig:
        """The simulator configuration."""

    @property
    def disabled(self) -> list[int]:
        """The chutes out of service, ascending (empty by default)."""

    @property
    def pinned(self) -> dict[int, int]:
        """``{chute: destination}`` of the pinned chutes (empty by default)."""

    @property
    def n_enabled_chutes(self) -> int:
        """The chutes in service: M less the disabled ones. The volume bounds ``U_j`` use this count."""

    @property
    def scenarios(self) -> list[tuple[str, float, NDArray[np.float64]]]:
        """The volume scenarios ``(name, probability, weights[N])``, probabilities summing to 1.

        Empty by default.
        """

    @property
    def destination_codes(self) -> tuple[str, ...] | None:
        """The destinations' codes (``("LON", "MAN", ..., "REC")``), N in destination order, or None.

        Codes name destinations in the files people write and the outputs they read; they change no
        simulation. ``Problem`` compares by identity; :func:`tmo.evaluate_batch` simulates the mappings of two
        problems that differ only in their codes as one problem, and :meth:`replace`,
        :meth:`scenario_problem`, pickling and the problem record (:meth:`to_dict`) keep them.
        """

    def scenario_problem(self, k: int) -> Problem:
        """The problem of scenario ``k``: this one with the scenario's weights and no scenarios.

        Its destination codes are kept.

        Raises:
            ConfigError: If there is no scenario ``k``.
        """

    def replace(
        self,
        *,
        n_agents: int | None = None,
        horizon: int | None = None,
        config: SimConfig | None = None,
        weights: Sequence[float] | NDArray[np.floating[Any]] | None = None,
        disabled: Sequence[int] | None = None,
        pinned: Mapping[int, int] | None = None,
        scenarios: Sequence[tuple[str, float, Sequence[float] | NDArray[np.floating[Any]]]] | None = None,
        destination_codes: Sequence[str] | None = None,
    ) -> Problem:
        """A copy with some parts replaced; the floor and N are kept, and so is every part not given.

        Args:
            n_agents: New N_a.
            horizon: New T.
            config: New configuration (its ``legacy_weights`` does not change the kept weights).
            weights: New destination weights.
            disabled: New disabled chutes (give ``[]`` to clear them; the pins are kept unless given too).
            pinned: New pinned chutes (give ``{}`` to clear them; the disabled chutes are kept unless given).
            scenarios: New volume scenarios (``[]`` removes them).
            destination_codes: New destination codes (N strings, as for the constructor; ``[]`` removes them).

        Returns:
            The new problem.

        Raises:
            ConfigError: If a new value is invalid.
        """

    def to_dict(self) -> dict[str, Any]:
        """The problem as self-contained JSON data (:func:`tmo.problem.problem_to_dict`)."""

    @staticmethod
    def from_dict(data: Mapping[str, Any], base: str | PathLike[str] | None = None) -> Problem:
        """A problem from a problem file's data (:func:`tmo.problem.problem_from_dict`).

        Raises:
            ConfigError: On unknown or missing fields, bad volumes or settings.
        """

    def save(self, path: str | PathLike[str]) -> None:
        """Writes a self-contained problem file (:func:`tmo.problem.save_problem`).

        Raises:
            TmoIOError: If the file cannot be written.
        """

    @staticmethod
    def load(path: str | PathLike[str]) -> Problem:
        """Reads a problem file (:func:`tmo.problem.load_problem`).

        Raises:
            TmoIOError: If the file cannot be read.
            ConfigError: If it is not a valid problem.
        """

def load_floor(
    path: str | PathLike[str],
    *,
    reading: str = "tmo",
    chutes: str | Sequence[int | Sequence[int]] | None = None,
    workstation_letter: str | None = None,
) -> Floor:
    """Reads a floor file: ``.map`` as MovingAI, anything else as the study's JSON.

    Args:
        path: The file. Without a ``name`` in the JSON, the floor is named after the file's stem.
        reading: ``"tmo"`` (the default: tmo's letters, ``@`` marks the chutes) or ``"lorr"``: a ``.map`` file
            in the League of Robot Runners' Start-Kit and PlanViz letters, whose chutes ``chutes`` names (see
            :meth:`Floor.from_layout`). The reading is never guessed from the file.
        chutes: With ``reading="lorr"``, and required there: ``"obstacles-next-to-endpoints"`` or a list
            of cell ids and ``(row, column)`` pairs.
        workstation_letter: With ``reading="lorr"`` only: ``"S"`` (the default) or ``"E"``, the letter of the
            workstations.

    Returns:
        The floor, in tmo's letters.

    Raises:
        TmoIOError: If the file cannot be read.
        FloorError: If it cannot be parsed or is not a valid floor (a LoRR-read map's errors use its letters).
        ConfigError: If ``reading``, ``chutes`` or ``workstation_letter`` is not one of the above.
    """

def evaluate_batch(
    problem: Problem,
    thetas: NDArray[np.int64],
    *,
    n_sims: int = 5,
    seed: int = 0,
    n_threads: int | None = None,
    index_offset: int = 0,
    record_visits: bool = False,
    record_positions: bool = False,
    check_plan: bool = False,
    record_usage: bool = False,
) -> dict[str, NDArray[Any]]:
    """Runs ``B x n_sims`` simulations with the GIL released and returns their results as numpy arrays.

    Simulation ``s`` of mapping ``b`` uses the ChaCha8 stream keyed by ``seed`` with stream id
    ``(index_offset + b) << 32 | s``: results are identical for any ``n_threads``, and chunks of a batch with
    matching ``index_offset`` give the same results as the whole batch. Prefer :func:`tmo.evaluate_batch`.

    Args:
        problem: The problem.
        thetas: ``[B, M]`` int64 destinations per chute.
        n_sims: Simulations per mapping (at least 1).
        seed: Master seed.
        n_threads: Threads of the local pool (None = all cores; 1 runs in the calling thread).
        index_offset: Index of the first mapping in the seed derivation.
        record_visits: Also return ``"visits"``, ``[B, n_sims, rows*cols]`` uint32 robot-steps per cell.
        record_positions: Also return ``"positions"``, ``[B, n_sims, T+1, N_a]`` uint32 robot cells at
            ``t = 0`` and after every step.
        check_plan: Check every step with the plan validator.
        record_usage: Also return uint32 ``"dest_recirculated"`` ``[B, n_sims, N]`` (drops of each
            destination sent to recirculation because all its chutes were closed), ``"chute_drops"``
            ``[B, n_sims, M]`` (packages dropped into each chute) and ``"chute_closed_steps"``
            ``[B, n_sims, M]`` (closed steps of each chute, cut at T), and float64 ``"chute_noise_excess"``
            and ``"chute_noise_excess_late"`` ``[B, n_sims, M]`` (per chute, the sum over its closures of the
            drawn closed-time noise minus its mean, and the same weighted by ``(T - t) / T``).

    Returns:
        ``[B, n_sims]`` arrays: int64 ``"pickups"``, ``"sorted"``, ``"recirculated"``, ``"closures"``,
        ``"closed_chute_steps"`` and float64 ``"throughput"``, ``"recirculation_rate"``,
        ``"sorted_per_step"``, ``"recirculated_share"``, plus the recorded arrays asked for.

    Raises:
        MappingError: If ``M`` is wrong or a mapping is invalid (the message names the first invalid one).
        ConfigError: If ``n_sims`` or ``n_threads`` is 0.
        InternalError: If ``check_plan`` finds a broken plan (a bug in tmo).
    """

def trace_simulation(
    problem: Problem,
    theta: NDArray[np.int64],
    *,
    seed: int = 0,
    mapping_index: int = 0,
    sim_index: int = 0,
) -> dict[str, Any]:
    """Runs one simulation traced step by step for a replay (the core's ``trace.rs``).

    It is the run of simulation ``sim_index`` of mapping ``mapping_index`` of :func:`evaluate_batch` under
    ``seed``: the same positions and counts (a test checks it), plus every task and every chute's state. Row 0
    is the start, row ``t + 1`` the state after step ``t``.

    Args:
        problem: The problem.
        theta: ``[M]`` int64 destinations per chute (a valid mapping).
        seed: Master seed.
        mapping_index: Index of the mapping in the seed derivation.
        sim_index: Index of the simulation in the seed derivation.

    Returns:
        ``"positions"`` uint32 ``[T+1, N_a]`` cells; ``"chute_open"`` bool ``[T+1, M]``; ``"carrying"``
        int64 ``[T+1, N_a]`` (the destination a robot carries, -1 none); per task, in the order given, int64
        arrays ``"task_robot"``, ``"task_dest"`` and ``"task_chute"`` (-1 for a pick-up), ``"task_goal"``
        (cell), ``"task_assigned"`` and ``"task_finished"`` (rows; -1 if unfinished at T); the counts
        ``"pickups"``, ``"sorted"``, ``"recirculated"``, ``"closures"``, ``"closed_chute_steps"`` (int) and
        ``"throughput"`` (float).

    Raises:
        MappingError: If the mapping is invalid.
        ConfigError: If an index is negative or the trace would be too large.
    """

def check_positions(floor: Floor, positions: NDArray[np.int64]) -> str | None:
    """Checks a recorded run with the plan validator.

    The first row must be conflict-free; each later row must follow from the previous one by moves to equal or
    4-adjacent traversable cells with no two robots on one cell and no two robots swapping cells.

    Args:
        floor: The floor of the run.
        positions: ``[T+1, N_a]`` int64 cell ids (use :func:`tmo.check_positions` for other integer dtypes).

    Returns:
        None if the run is valid, else a description of the first violation (step, robots and cells).
    """

def seven_two_one(n: int, *, legacy: bool = False) -> NDArray[np.float64]:
    """The study's 7:2:1 destination weights over ``n`` entries, normalised to sum 1.

    10% of the entries carry 70% of the volume, the next 20% carry 20% and the rest 10%, with ``1/(i+1)``
    weighting inside each tier.

    Args:
        n: Number of entries (N, recirculation included).
        legacy: Reproduce the study code, which leaves entry ``floor(0.3 n)`` at zero (e.g. 30 for n = 100).

    Returns:
        ``[n]`` weights.

    Raises:
        ConfigError: If ``n`` is 0.
    """

def mapping_violations(problem: Problem, theta: NDArray[np.int64]) -> list[tuple[str, int, int]]:
    """Every way in which ``theta`` is not a valid mapping for ``problem``.

    Args:
        problem: The problem.
        theta: ``[M]`` int64 destinations per chute.

    Returns:
        An empty list for a valid mapping, else tuples ``("length", got, expected)`` (reported alone),
        ``("out_of_range", chute, destination)`` and ``("no_chute", -1, destination)``.
    """

def volume_bounds(problem: Problem, delta: float = 1.5) -> NDArray[np.int64]:
    """The volume bound of each destination: ``U_j = ceil(max(1, delta * M * v_j))``.

    ``v`` is the problem's weight vector normalised over all N entries (recirculation included) and ``M`` the
    floor's number of chutes. A valid mapping in the sense of :func:`repair_batch` gives destination ``j``
    between 1 and ``U_j`` chutes.

    Args:
        problem: The problem.
        delta: The slack factor (the study uses 1.5); a finite number > 0.

    Returns:
        ``[N]`` int64 bounds.

    Raises:
        ConfigError: If ``delta`` is not a finite number > 0.
    """

def repair_batch(
    problem: Problem,
    thetas: NDArray[np.int64],
    *,
    delta: float = 1.5,
    n_threads: int | None = None,
) -> NDArray[np.int64]:
    """Repairs each mapping of a batch to the valid mapping with the fewest changed chutes, GIL released.

    Exact: with ``c_j`` the in-range entries equal to ``j``, ``E`` the out-of-range entries
    plus ``sum_j max(0, c_j - U_j)`` and ``D`` the number of destinations with ``c_j = 0``, exactly
    ``max(E, D)`` chutes change, which is the optimum of the MILP. Deterministic: the chutes freed are the
    highest-index ones of over-full destinations (then, if needed, of the fullest destinations); freed chutes,
    in ascending index, go first to the empty destinations (ascending), then to the destination with the most
    spare capacity ``U_j - n_j`` (ties: lowest index). A valid mapping comes back unchanged. Results are
    identical for any ``n_threads``.

    Args:
        problem: The problem.
        thetas: ``[B, M]`` int64 destinations per chute; any values (entries outside ``0..N`` always change).
        delta: The slack factor of the volume bounds (see :func:`volume_bounds`).
        n_threads: Threads of the local pool (None = all cores; 1 runs in the calling thread).

    Returns:
        ``[B, M]`` int64 valid mappings: every destination has ``1..=U_j`` chutes.

    Raises:
        MappingError: If ``thetas`` does not have ``M`` columns.
        ConfigError: If the problem is infeasible (fewer chutes than destinations, or more chutes than
            ``sum_j U_j``: raise ``delta``), checked before any work; if ``delta`` is not a finite number > 0;
            if ``n_threads`` is 0 or negative.
    """

def chute_workstation_distance(floor: Floor) -> NDArray[np.int64]:
    """Path length from each chute to the nearest workstation.

    The breadth-first-search distance from the chute with that chute made passable and every other chute and
    obstacle blocked: 1 plus the smallest distance to a workstation among the chute's traversable
    4-neighbours. Min-dist greedy sorts chutes by it and the AMDW measure averages it.

    Args:
        floor: The floor.

    Returns:
        ``[M]`` int64 distances, in chute-index order.
    """

def greedy_min_dist(problem: Problem) -> NDArray[np.int64]:
    """The min-dist greedy mapping of the study.

    Chutes are taken in ascending :func:`chute_workstation_distance` (ties by chute index); destinations in
    descending weight (stable in index), destination ``k`` wanting ``m_k = floor(v_k * M) + 1`` chutes. Each
    destination in turn takes the next chutes while it has fewer than ``m_k`` and more chutes remain than
    destinations after it. Always valid (every destination gets a chute); chutes left over after the loop
    (only possible through rounding) go one each to the destinations in order, cycling.

    Args:
        problem: The problem.

    Returns:
        ``[M]`` int64 destination per chute.
    """

def greedy_cluster(problem: Problem) -> NDArray[np.int64]:
    """The cluster greedy mapping of the study.

    Destinations in descending weight (stable in index); the destination at 0-based position ``k`` takes
    ``min(m_k, max(remaining - (N - k - 1), 0))`` chutes: first the lowest-index chute (``k = 0``) or the
    unassigned chute with the largest mean Euclidean distance to the centroids of the destinations already
    placed, then repeatedly the unassigned chute with the smallest mean Euclidean distance to its chosen
    chutes; then its centroid is recorded. Distances are between chute cells in ``(row, col)`` coordinates;
    ties (within a relative 1e-9) go to the lowest chute index. Always valid; leftovers as in
    :func:`greedy_min_dist`.

    Args:
        problem: The problem.

    Returns:
        ``[M]`` int64 destination per chute.
    """

def destination_spreads(problem: Problem, thetas: NDArray[np.int64]) -> NDArray[np.float64]:
    """Each destination's chute spread ``x_d`` for a batch of valid mappings.

    ``x_d`` is the mean Euclidean distance, in ``(row, col)`` cells, of the destination's chutes from their
    centroid (0 for a single chute): the value the simulator puts into the closed time
    ``closed_coef * x_d**2 + closed_base`` of each of the destination's chutes.

    Args:
        problem: The problem.
        thetas: ``[B, M]`` int64 valid mappings.

    Returns:
        ``[B, N]`` float64 spreads (the recirculation destination's included).

    Raises:
        MappingError: If ``thetas`` does not have ``M`` columns or a mapping is invalid (the message names the
            first invalid one).
    """

def measures_batch(
    problem: Problem,
    thetas: NDArray[np.int64],
    *,
    top_share: float = 0.05,
) -> NDArray[np.float64]:
    """The two QD measures, AMDW and ACD, of each mapping of a batch, with the GIL released.

    Both are taken over the chutes of the high-volume destinations: the top ``top_share`` of the ``N - 1``
    package destinations by weight (recirculation excluded; ``round(top_share * (N - 1))``, at least 1; ties
    by index). AMDW is the mean :func:`chute_workstation_distance` of those chutes; ACD the mean Euclidean
    distance, in ``(row, col)`` cells, of each of those chutes to the centroid of its own destination's
    chutes.

    Args:
        problem: The problem.
        thetas: ``[B, M]`` int64 valid mappings.
        top_share: Share of the package destinations measured, in ``(0, 1]``.

    Returns:
        ``[B, 2]`` float64: column 0 AMDW, column 1 ACD.

    Raises:
        MappingError: If ``thetas`` does not have ``M`` columns or a mapping is invalid (the message names the
            first invalid one).
        ConfigError: If ``top_share`` is not in ``(0, 1]``.
    """
