"""Figures of quadcart's results, drawn with matplotlib.

- :func:`identification`: measured against estimated body rates (the thesis'
  Fig. 3.1) and the convergence of every identified parameter with its ±3σ
  band and the truth (Fig. 3.2), from :func:`quadcart.identify`, a flight of
  :func:`quadcart.simulate`, or a PX4 log (:func:`quadcart.px4.identify`:
  what was not identifiable greyed, the guesses, PX4's own figure).
- :func:`trajectory`: setpoints and a planned trajectory in 3D and in the
  x-y, x-z and y-z projections, with its corridors, beside the trajectory
  planned without them (Fig. 4.1).
- :func:`tracking`: a closed-loop flight: reference against flown path,
  position and attitude error, motor commands with the saturated stretches
  shaded, the cart angle.
- :func:`sweep`: a Monte-Carlo campaign of :func:`quadcart.sweep`: the
  histogram of a metric over the runs, and the metric against each perturbed
  input.

Every function returns a :class:`matplotlib.figure.Figure` built with the
object-oriented API: no pyplot, no global state, nothing is shown, so it works
headless (``fig.savefig("flight.png")``) and displays in a notebook. Drawing
needs the optional dependency matplotlib (``pip install 'quadcart[plot]'``);
this module imports it only when a figure is drawn, and raises an
``ImportError`` that says what to install.

The figures can be inspected: each axes has a label (``ax.get_label()``:
``"omega_x"``, ``"max_thrust_over_mass"``, ``"x-y"``, ``"motor"``...), and the
artists carry the labels and gids listed in each function's documentation.
Units are SI, angles in radians, except the attitude error of :func:`tracking`,
in degrees like the flight's summary. ``docs/plots.md`` shows each figure.
"""

from __future__ import annotations

import importlib
import itertools
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Optional, Protocol, Union, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import _array, _is_integer, _is_real, _is_sequence, _names, _times, _type_name
from ._core import ParameterEkf, QuadcartError, Trajectory, Vehicle
from ._identification import Identification
from ._keywords import keyword_options

if TYPE_CHECKING:
    # matplotlib is optional: without it these are Any, so that type-checking
    # quadcart (mypy, stubtest) needs no matplotlib; with it they are checked.
    # (Private names: stubtest skips them when they are Any.)
    from matplotlib.axes import Axes as _Axes  # type: ignore[import-not-found, unused-ignore]
    from matplotlib.figure import Figure as _Figure  # type: ignore[import-not-found, unused-ignore]
    from matplotlib.gridspec import SubplotSpec as _SubplotSpec  # type: ignore[import-not-found, unused-ignore]

__all__ = [
    "MAX_SAMPLES",
    "PARAMETER_LABELS",
    "IdentifiedFlight",
    "SweptCampaign",
    "TrackedFlight",
    "identification",
    "sweep",
    "tracking",
    "trajectory",
]

_Array = NDArray[np.float64]
# A width for every segment, or one per segment with inf or None for none.
_Corridor = Union[float, Sequence[Optional[float]], ArrayLike, None]
# mpl_toolkits.mplot3d ships without type information: its axes are Any here.
_Axes3D = Any

MAX_SAMPLES = 100_000
"""The most sample times of :func:`trajectory`: far more than a figure shows
(a pixel is a few hundred of them), while the samples stay a few MB."""

PARAMETER_LABELS: dict[str, tuple[str, str]] = {
    "max_thrust_over_mass": (r"$A_F\Omega_{max}^2/m$", "m/s²"),
    "max_thrust_over_ixx": (r"$A_F\Omega_{max}^2/I_{xx}$", "1/(m·s²)"),
    "max_thrust_over_iyy": (r"$A_F\Omega_{max}^2/I_{yy}$", "1/(m·s²)"),
    "max_torque_over_izz": (r"$B_F\Omega_{max}^2/I_{zz}$", "1/s²"),
    "cog_offset_x": (r"$\Delta l_x$", "m"),
    "cog_offset_y": (r"$\Delta l_y$", "m"),
    "motor_time_constant": (r"$\tau$", "s"),
    "max_thrust_over_izz": (r"$A_F\Omega_{max}^2/I_{zz}$", "1/(m·s²)"),
}
"""Symbol (matplotlib mathtext) and unit of each estimated parameter
(:data:`quadcart.PARAMETER_NAMES`), as on the y axes of :func:`identification`."""

_AXIS_NAMES = ("x", "y", "z")
_PROJECTIONS = ((0, 1), (0, 2), (1, 2))  # x-y, x-z, y-z
_ROTOR_COLOURS = ("C0", "C1", "C2", "C3")


class IdentifiedFlight(Protocol):
    """What :func:`identification` reads from a flight (a
    :class:`quadcart.FlightResult`): ``t`` (N,) s, ``imu_gyro`` and ``omega``
    (N, 3) rad/s, ``estimate`` and ``estimate_std`` (N, P) in the order of
    ``parameter_names``, ``nis`` (N,), and ``summary["parameters"][name]["truth"]``
    (see :meth:`quadcart.Identification.from_flight`)."""

    @property
    def t(self) -> _Array: ...
    @property
    def imu_gyro(self) -> _Array: ...
    @property
    def nis(self) -> _Array: ...
    @property
    def omega(self) -> _Array: ...
    @property
    def estimate(self) -> _Array: ...
    @property
    def estimate_std(self) -> _Array: ...
    @property
    def parameter_names(self) -> list[str]: ...
    @property
    def summary(self) -> Mapping[str, Any]: ...


class TrackedFlight(Protocol):
    """What :func:`tracking` reads from a flight (a :class:`quadcart.FlightResult`):
    ``t`` (N,) s, ``centre_of_mass`` and ``reference_position`` (N, 3) m,
    ``tracking_error`` (N,) m, ``attitude_error`` (N,) rad, ``u_in`` (N, 4),
    ``saturated`` (N,) bool (or 0 and 1) and ``cart_angle`` (N,) rad. A ``trajectory``
    (:class:`quadcart.Trajectory`) and a ``summary`` dict are used when present."""

    @property
    def t(self) -> _Array: ...
    @property
    def centre_of_mass(self) -> _Array: ...
    @property
    def reference_position(self) -> _Array: ...
    @property
    def tracking_error(self) -> _Array: ...
    @property
    def attitude_error(self) -> _Array: ...
    @property
    def u_in(self) -> _Array: ...
    @property
    def saturated(self) -> NDArray[np.bool_]: ...
    @property
    def cart_angle(self) -> _Array: ...



class SweptCampaign(Protocol):
    """What :func:`sweep` reads from a campaign (a :class:`quadcart.SweepResult`):
    ``table``, a mapping column → values (N,) with the metric, the drawn columns
    and ``error`` (str, empty for a run that flew), and ``drawn_columns``, the
    names of the perturbed inputs' columns."""

    @property
    def table(self) -> Mapping[str, Any]: ...
    @property
    def drawn_columns(self) -> Sequence[str]: ...

# ---- matplotlib, imported when a figure is drawn ------------------------------------


def _matplotlib(name: str) -> Any:
    """The matplotlib module ``name``, or an ImportError that says how to install it."""
    try:
        return importlib.import_module(name)
    except ImportError as err:
        raise ImportError(
            "quadcart.plot draws with matplotlib, which is not installed: "
            "pip install 'quadcart[plot]' (or pip install matplotlib)"
        ) from err


def _new_figure(width: float, height: float) -> _Figure:
    figure_module = _matplotlib("matplotlib.figure")
    _matplotlib("mpl_toolkits.mplot3d")  # registers the "3d" projection
    fig: _Figure = figure_module.Figure(figsize=(width, height), layout="constrained")
    return fig


def _axes3d(fig: _Figure, spec: _SubplotSpec, label: str) -> _Axes3D:
    ax = fig.add_subplot(spec, projection="3d", label=label)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    return ax


def _axes2d(fig: _Figure, spec: _SubplotSpec, label: str, projection: tuple[int, int]) -> _Axes:
    ax = fig.add_subplot(spec, label=label)
    ax.set_xlabel(f"{_AXIS_NAMES[projection[0]]} (m)")
    ax.set_ylabel(f"{_AXIS_NAMES[projection[1]]} (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    return ax


# ---- input checking (the shared checks are in quadcart._checks) -------------------------


def _same_length(t: _Array, **arrays: NDArray[Any]) -> None:
    for name, array in arrays.items():
        if len(array) != len(t):
            raise QuadcartError(f"`{name}`: has {len(array)} rows, `t` has {len(t)}")


def _number(value: object, name: str = "truth", key: str | None = None) -> float:
    """``value`` (the entry ``key`` of the argument ``name``) as a float; NaN (unknown) when it is None."""
    if _is_real(value):
        return float(cast(float, value))
    if value is None:
        return math.nan
    where = f"`{name}`" if key is None else f"`{name}`: {key}"
    raise QuadcartError(f"{where}: expected a number or None, got {_type_name(value)}")


def _numbers(name: str, value: object, expected: str) -> dict[str, float]:
    """A mapping ``{name: number}`` (None is NaN, unknown) as a dict, or a QuadcartError
    saying that ``expected`` was."""
    if not isinstance(value, Mapping):
        raise QuadcartError(f"`{name}`: expected {expected}, got {_type_name(value)}")
    numbers: dict[str, float] = {}
    for key, entry in value.items():
        if not isinstance(key, str):
            raise QuadcartError(f"`{name}`: parameter names must be strings, got {_type_name(key)}")
        numbers[key] = _number(entry, name, key)
    return numbers


def _attributes(name: str, value: object, protocol: type, expected: str) -> None:
    """That ``value`` has every attribute (property) of the Protocol ``protocol``."""
    wanted = [attr for attr, member in vars(protocol).items() if isinstance(member, property)]
    missing = [attr for attr in wanted if not hasattr(value, attr)]
    if missing:
        raise QuadcartError(
            f"`{name}`: expected {expected} (an object with the attributes {', '.join(wanted)}), "
            f"got {_type_name(value)} without {', '.join(missing)}"
        )


def _trajectory(name: str, value: object) -> Trajectory:
    if not isinstance(value, Trajectory):
        raise QuadcartError(f"`{name}`: expected a quadcart.Trajectory, got {_type_name(value)}")
    return value


def _corridor_widths(corridor: _Corridor, segments: int) -> _Array:
    """Per-segment corridor widths ``(segments,)``, ``inf`` where there is none.

    As for :func:`quadcart.plan`, a width is positive (a corridor of width 0
    admits no trajectory), or inf or None for none."""
    if corridor is None:
        return np.full(segments, np.inf)
    try:
        given = np.asarray(cast(Any, corridor), dtype=object)  # None entries stay None
    except (TypeError, ValueError, RecursionError) as err:
        raise QuadcartError(f"`corridor`: expected widths in m, inf or None ({type(err).__name__}: {err})") from err
    if given.ndim == 0:
        values = [given.item()] * segments
    elif given.shape == (segments,):
        values = list(given)
    else:
        raise QuadcartError(f"`corridor`: expected a width or one per segment ({segments},), got shape {given.shape}")
    widths = np.full(segments, np.inf)
    for i, value in enumerate(values):
        where = "`corridor`" if given.ndim == 0 else f"`corridor`: segment {i}"
        if value is None:
            continue
        if not _is_real(value):
            raise QuadcartError(f"{where}: expected a width in m, inf or None, got {_type_name(value)}")
        widths[i] = float(value)
        if not widths[i] > 0.0:  # NaN too
            raise QuadcartError(f"{where}: width must be positive, inf or None, got {widths[i]:.6g}")
    return widths


# ---- corridor geometry --------------------------------------------------------------------


def _corridor_section(direction: _Array, width: float) -> _Array:
    """Vertices ``(k, 3)``, in order around the unit vector ``direction`` (u),
    of the corridor's cross-section ``{d : d · u = 0, ‖d‖∞ <= width}``: where the
    plane through the centre of the cube ``[-width, width]³`` normal to u cuts
    it, a rectangle or a hexagon (between 4 and 6 of the cube's edges)."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # the unit cube, scaled at the end
    side = corners @ direction
    tol = 1e-12
    points: list[_Array] = []
    for a, b in itertools.combinations(range(8), 2):
        if np.count_nonzero(corners[a] != corners[b]) != 1:
            continue  # not a cube edge
        fa, fb = side[a], side[b]
        if abs(fa) <= tol:
            points.append(corners[a])
        if abs(fb) <= tol:
            points.append(corners[b])
        if (fa < -tol and fb > tol) or (fa > tol and fb < -tol):
            points.append(corners[a] + fa / (fa - fb) * (corners[b] - corners[a]))
    section = np.array(points) * width
    # Order around the axis (and drop the corners counted on several edges).
    e1 = np.cross(direction, np.eye(3)[int(np.argmin(np.abs(direction)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(direction, e1)
    angle = np.round(np.arctan2(section @ e2, section @ e1), 9)
    _, keep = np.unique(angle, return_index=True)
    ordered: _Array = section[keep]
    return ordered


def _corridor_solid(start: _Array, end: _Array, width: float) -> list[_Array] | None:
    """The faces of the corridor around the segment ``start``-``end``: the
    points whose offset perpendicular to the segment's line has an ∞-norm of at
    most ``width`` (thesis 4.25), between the planes through both ends; ``None``
    for a segment of zero length, which has no corridor (as in the planner)."""
    length = float(np.linalg.norm(end - start))
    if not length > 0.0:
        return None
    section = _corridor_section((end - start) / length, width)
    near, far = start + section, end + section
    k = len(section)
    sides = [np.array([near[i], near[(i + 1) % k], far[(i + 1) % k], far[i]]) for i in range(k)]
    return [near, far, *sides]


def _convex_hull(points: _Array) -> _Array:
    """Vertices ``(k, 2)`` of the convex hull of ``points`` ``(n, 2)``, counter-clockwise
    (Andrew's monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    pts = [tuple(p) for p in points[order]]

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, ...]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64)


def _corridors(waypoints: _Array, widths: _Array) -> list[list[_Array]]:
    """The faces of every drawn corridor, in segment order."""
    solids = []
    for i, width in enumerate(widths):
        if math.isfinite(width):
            solid = _corridor_solid(waypoints[i], waypoints[i + 1], float(width))
            if solid is not None:
                solids.append(solid)
    return solids


def _draw_corridors(
    axes3d: _Axes3D | None, axes2d: Sequence[_Axes], projections: Sequence[tuple[int, int]], solids: list[list[_Array]]
) -> None:
    polygon = _matplotlib("matplotlib.patches").Polygon
    for n, faces in enumerate(solids):
        label = "corridor" if n == 0 else "_corridor"
        if axes3d is not None:
            poly3d = _matplotlib("mpl_toolkits.mplot3d.art3d").Poly3DCollection
            collection = poly3d(faces, facecolor="C2", edgecolor="C2", alpha=0.12, linewidths=0.5, label=label)
            collection.set_gid("corridor")
            axes3d.add_collection3d(collection)
        vertices = np.vstack(faces)
        for ax, (a, b) in zip(axes2d, projections):
            patch = polygon(
                _convex_hull(vertices[:, [a, b]]), closed=True, facecolor="C2", edgecolor="C2", alpha=0.2, label=label
            )
            patch.set_gid("corridor")
            ax.add_patch(patch)


def _setpoints(ax: Any, waypoints: _Array, dims: Sequence[int]) -> None:
    """Setpoints as markers, numbered from 0 (segment i runs from setpoint i to i + 1)."""
    coords = [waypoints[:, d] for d in dims]
    ax.plot(*coords, linestyle="none", marker="o", color="k", markersize=5, label="setpoints")
    for i, point in enumerate(waypoints):
        ax.text(*(point[d] for d in dims), f" {i}", fontsize=8, color="k")


def _fit(ax: _Axes, points: _Array, projection: tuple[int, int]) -> None:
    """Shows all of ``points`` ``(n, 3)`` projected on ``projection``; the equal
    aspect then widens one of the ranges (``adjustable="datalim"``)."""
    ax.update_datalim(points[:, list(projection)])
    ax.autoscale_view()


def _cube_limits(ax: _Axes3D, points: _Array) -> None:
    """Equal scales on the three axes, around ``points`` ``(n, 3)``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = max(0.5 * float(np.max(hi - lo)) * 1.05, 1e-3)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


# ---- identification (Figs. 3.1, 3.2) ------------------------------------------------------


class _Px4Marks:
    """What a :func:`quadcart.px4.identify` result adds to the parameter axes:
    the guesses, which parameters were not identifiable or frozen, and PX4's
    ``max_thrust_over_mass`` from its hover thrust estimate (NaN without)."""

    def __init__(self, result: Identification) -> None:
        self.guess: dict[str, float] = {}
        self.unsupported: set[str] = set()
        self.frozen: set[str] = set()
        self.hover_thrust = math.nan
        if result.identifiable is None:
            return
        guess = result.guess
        self.guess = _numbers("result.guess", {} if guess is None else guess, "a mapping of parameter name → number")
        identifiable = result.identifiable
        if not isinstance(identifiable, Mapping) or not all(
            isinstance(ok, (bool, np.bool_)) for ok in identifiable.values()
        ):
            raise QuadcartError(
                f"`result.identifiable`: expected a mapping of parameter name → bool, got {_type_name(identifiable)}"
            )
        self.unsupported = {str(n) for n, ok in identifiable.items() if not ok}
        self.frozen = set(_names("result.frozen", result.frozen))
        px4: object = {} if result.px4 is None else result.px4
        if not isinstance(px4, Mapping):
            raise QuadcartError(f"`result.px4`: expected a mapping (PX4's own figures), got {_type_name(px4)}")
        self.hover_thrust = _number(px4.get("max_thrust_over_mass"), "result.px4", "max_thrust_over_mass")

    def note(self, name: str) -> str | None:
        """``"not identifiable"``, ``"frozen"`` (held at the guess on request) or None."""
        if name in self.unsupported:
            return "not identifiable"
        if name in self.frozen:
            return "frozen"
        return None


def _identification(result: object) -> Identification:
    """The one conversion of what :func:`identification` draws: an
    :class:`quadcart.Identification` as it is, a flight through
    :meth:`quadcart.Identification.from_flight`."""
    if isinstance(result, Identification):
        return result
    if isinstance(result, Mapping):
        raise QuadcartError(
            f"`result`: expected a quadcart.Identification or a quadcart.FlightResult, got a {_type_name(result)} "
            "(quadcart.identify and quadcart.px4.identify return an Identification since 0.1)"
        )
    _attributes("result", result, IdentifiedFlight, "a quadcart.Identification or a quadcart.FlightResult")
    return Identification.from_flight(cast(Any, result))


def _vehicle_truth(vehicle: Vehicle) -> dict[str, float]:
    return {name: value for name, (value, _) in ParameterEkf(vehicle).estimate().items()}


def identification(
    result: Identification | IdentifiedFlight,
    *,
    t: ArrayLike | None = None,
    gyro: ArrayLike | None = None,
    truth: Mapping[str, float] | Vehicle | None = None,
    names: Sequence[str] | None = None,
) -> _Figure:
    """The identification: body rates (thesis Fig. 3.1) and parameters (Fig. 3.2).

    Left, one axes per body axis (labels ``"omega_x"``, ``"omega_y"``,
    ``"omega_z"``): the measured gyro samples (line ``"measured"``) against the
    filter's estimate ω̂ (line ``"estimated"``). Right, one axes per parameter
    (labelled with its name, y axis with its symbol and unit from
    :data:`PARAMETER_LABELS`): the estimate over time (line ``"estimate"``),
    its ±3σ band (a ``PolyCollection`` from ``fill_between``, label ``"±3σ"``;
    σ is the filter's first-order standard deviation) and, where known, the
    truth (a horizontal line ``"truth"``).

    A :func:`quadcart.px4.identify` result shows what the log supported: each
    parameter's guess (horizontal line ``"guess"``); a parameter that was not
    identifiable (or frozen on request) greyed, its estimate and band in grey
    (held at the guess and its prior σ), the axes background grey and a text
    ``"not identifiable"`` (or ``"frozen"``) with that gid across it; and on
    ``max_thrust_over_mass`` PX4's own figure from its hover thrust estimate
    (horizontal line ``"PX4 hover_thrust_estimate"``, ``result["px4"]``).

    Parameters
    ----------
    result
        A :class:`quadcart.Identification` (of :func:`quadcart.identify` or
        :func:`quadcart.px4.identify`), or a :class:`quadcart.FlightResult`,
        drawn as :meth:`quadcart.Identification.from_flight` converts it: a
        flight records no rate estimate, so its rate axes show the gyro
        (``imu_gyro``) against the true body rates (``omega``, line
        ``"true"``), and its truths come from ``summary["parameters"]``.
    t
        Sample times (N,) s instead of ``result.t``.
    gyro
        The measured body rates (N, 3) rad/s instead of ``result.gyro``; with
        neither, the rate axes show only the estimate.
    truth
        The true parameter values, ``{name: value}`` (names of the result;
        a non-finite value counts as unknown), or a :class:`quadcart.Vehicle`
        whose parameters are taken as the filter defines them
        (``ParameterEkf(vehicle).estimate()``: rotor averages, the cart at
        angle 0). Default: ``result.truth`` (a flight's summary), else none.
    names
        The parameters to draw, in order; default all of the result's.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        matplotlib is not installed.
    quadcart.QuadcartError
        A ``result`` that is neither (an object without the attributes of
        :class:`IdentifiedFlight`);
        ``t`` not finite and strictly increasing, ``gyro`` not finite; arrays
        of the wrong shape or not real numbers; a ``truth`` that is neither a
        mapping of names to numbers nor a Vehicle; unknown parameter names; a
        flight without an estimator.
    """
    ident = _identification(result)
    flight = ident.omega_source == "truth"
    rate_label = "true" if flight else "estimated"
    # What the arrays are called where they came from.
    fields = ("estimate", "estimate_std", "omega") if flight else ("result.parameters", "result.std", "result.omega")
    t = ident.t if t is None else t
    gyro = ident.gyro if gyro is None else gyro
    all_names = _names("result.names", ident.names)
    if not all_names:
        raise QuadcartError("`result`: no parameter was estimated (no names)")
    estimate, std, rates = ident.parameters, ident.std, ident.omega
    known: Mapping[str, float] = {} if ident.truth is None else ident.truth
    times = _times("t", t)
    if len(times) == 0:
        raise QuadcartError("`t`: no samples")
    p = len(all_names)
    estimate = _array(fields[0], estimate, (None, p))
    std = _array(fields[1], std, (None, p))
    rates = _array(fields[2], rates, (None, 3))
    _same_length(times, **dict(zip(fields, (estimate, std, rates))))
    measured = None if gyro is None else _array("gyro", gyro, (None, 3), finite=True)
    if measured is not None:
        _same_length(times, gyro=measured)

    if truth is not None:
        if isinstance(truth, Vehicle):
            known = _vehicle_truth(truth)
        else:
            known = _numbers("truth", truth, "a mapping of parameter name → number, or a quadcart.Vehicle")
            unknown = [name for name in known if name not in all_names]
            if unknown:
                raise QuadcartError(f"`truth`: unknown parameters {unknown}; the result has {all_names}")
    drawn = all_names if names is None else _names("names", names)
    missing = [name for name in drawn if name not in all_names]
    if missing:
        raise QuadcartError(f"`names`: unknown parameters {missing}; the result has {all_names}")
    if not drawn:
        raise QuadcartError("`names`: no parameter to draw")

    rows = max(3, math.ceil(len(drawn) / 2))
    fig = _new_figure(15.0, max(7.0, 2.1 * rows))
    outer = fig.add_gridspec(1, 2, width_ratios=(1.0, 2.0))
    left = outer[0].subgridspec(3, 1)
    right = outer[1].subgridspec(rows, 2)

    first = fig.add_subplot(left[0], label="omega_x")
    for axis in range(3):
        ax = first if axis == 0 else fig.add_subplot(left[axis], label=f"omega_{_AXIS_NAMES[axis]}", sharex=first)
        if measured is not None:
            ax.plot(times, measured[:, axis], color="0.6", linewidth=0.8, label="measured")
        ax.plot(times, rates[:, axis], color="C0", linewidth=1.2, label=rate_label)
        ax.set_ylabel(f"$\\omega_{_AXIS_NAMES[axis]}$ (rad/s)")
        ax.grid(True, alpha=0.3)
        if axis == 0:
            ax.set_title("body rates")
            ax.legend(loc="upper right", fontsize=8)
        if axis == 2:
            ax.set_xlabel("t (s)")

    marks = _Px4Marks(ident)
    for n, name in enumerate(drawn):
        column = all_names.index(name)
        ax = fig.add_subplot(right[n // 2, n % 2], label=name, sharex=first)
        value, sigma = estimate[:, column], std[:, column]
        note = marks.note(name)
        colour = "0.55" if note else "C0"
        band = (value - 3 * sigma, value + 3 * sigma)
        ax.fill_between(times, *band, color=colour, alpha=0.2, linewidth=0, label="±3σ")
        ax.plot(times, value, color=colour, linewidth=1.2, label="estimate")
        shown = value[np.isfinite(value)]
        true = known.get(name, math.nan)
        if math.isfinite(true):
            ax.axhline(true, color="C3", linestyle="--", linewidth=1.0, label="truth")
            shown = np.append(shown, true)
        guess = marks.guess.get(name, math.nan)
        if math.isfinite(guess):
            ax.axhline(guess, color="0.3", linestyle=":", linewidth=1.0, label="guess")
            shown = np.append(shown, guess)
        if name == "max_thrust_over_mass" and math.isfinite(marks.hover_thrust):
            ax.axhline(marks.hover_thrust, color="C2", linestyle="-.", linewidth=1.0, label="PX4 hover_thrust_estimate")
            shown = np.append(shown, marks.hover_thrust)
        symbol, unit = PARAMETER_LABELS.get(name, ("", ""))
        ax.set_title(name if note is None else f"{name} ({note})", fontsize=10)
        if note is not None:
            ax.set_facecolor("0.93")
            text = ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", va="center", color="0.35", fontsize=12)
            text.set_gid(note)
        ax.set_ylabel(f"{symbol} ({unit})" if unit else name)
        ax.grid(True, alpha=0.3)
        if shown.size:
            # The estimate and the truth in view; the early, wide band may leave it.
            lo, hi = float(shown.min()), float(shown.max())
            final_sigma = float(sigma[-1]) if math.isfinite(sigma[-1]) else 0.0
            pad = max(0.1 * (hi - lo), 4 * final_sigma, 1e-3 * max(abs(lo), abs(hi)), 1e-12)
            ax.set_ylim(lo - pad, hi + pad)
        if n == 0:
            ax.legend(loc="upper right", fontsize=8)
        if n >= len(drawn) - 2:
            ax.set_xlabel("t (s)")
    if len(times) > 1:
        first.set_xlim(float(times[0]), float(times[-1]))
    return fig


# ---- trajectory (Fig. 4.1) ------------------------------------------------------------------


def _trajectory_block(
    fig: _Figure,
    spec: _SubplotSpec,
    traj: Trajectory,
    waypoints: _Array,
    solids: list[list[_Array]],
    times: _Array,
    prefix: str,
    title: str,
) -> tuple[_Axes3D, list[_Axes], _Array]:
    grid = spec.subgridspec(2, 2)
    positions = traj.sample(times)
    ax3 = _axes3d(fig, grid[0, 0], f"{prefix}3d")
    ax3.plot(positions[:, 0], positions[:, 1], positions[:, 2], color="C0", label="trajectory")
    _setpoints(ax3, waypoints, (0, 1, 2))
    ax3.set_title(title)
    axes = [
        _axes2d(fig, grid[0, 1], f"{prefix}x-y", (0, 1)),
        _axes2d(fig, grid[1, 0], f"{prefix}x-z", (0, 2)),
        _axes2d(fig, grid[1, 1], f"{prefix}y-z", (1, 2)),
    ]
    for ax, (a, b) in zip(axes, _PROJECTIONS):
        ax.plot(positions[:, a], positions[:, b], color="C0", label="trajectory")
        _setpoints(ax, waypoints, (a, b))
    _draw_corridors(ax3, axes, _PROJECTIONS, solids)
    axes[0].legend(loc="best", fontsize=8)
    return ax3, axes, positions


@keyword_options("waypoints", "corridor")
def trajectory(
    traj: Trajectory,
    *,
    waypoints: ArrayLike | None = None,
    corridor: _Corridor = None,
    unconstrained: Trajectory | None = None,
    samples: int = 500,
) -> _Figure:
    """Setpoints and a planned trajectory, with its corridors (thesis Fig. 4.1).

    For each trajectory a block of four axes: 3D (label ``"3d"``) and the
    projections ``"x-y"``, ``"x-z"``, ``"y-z"`` (equal scales). Each shows the
    trajectory (line ``"trajectory"``, ``traj.sample`` at ``samples`` times
    evenly spaced over ``[0, traj.duration]``), the setpoints (line
    ``"setpoints"``, numbered from 0: segment ``i`` runs from setpoint ``i`` to
    ``i + 1``) and every corridor: the points whose offset perpendicular to the
    segment's line has an ∞-norm of at most the width δ (thesis 4.25), between
    the planes through the segment's ends; a prism, drawn exactly: in 3D as a
    translucent ``Poly3DCollection``, in each projection as a ``Polygon``
    patch (its outline), all with gid ``"corridor"``: one per constrained
    segment and axes.

    With ``unconstrained``, a second block beside the first (labels
    ``"unconstrained 3d"``, ``"unconstrained x-y"``...) shows that trajectory
    with the same setpoints and corridors, so that where it leaves them is
    seen; both blocks have the same limits.

    Parameters
    ----------
    traj
        The trajectory, e.g. ``quadcart.plan(..., corridor=...)``.
    waypoints
        The setpoints ``(m + 1, 3)`` m; default ``traj.waypoints``. The
        corridors are drawn around the segments between consecutive setpoints.
    corridor
        Corridor widths δ (m), positive: one for every segment, or one per segment
        ``(m,)`` with ``inf`` or ``None`` for none, as for
        :func:`quadcart.plan`. Default: ``traj.corridor`` (none if it has none).
    unconstrained
        The same setpoints planned without corridors, drawn beside ``traj``.
    samples
        Number of sample times, 2 to :data:`MAX_SAMPLES`.

    Returns a :class:`matplotlib.figure.Figure`; without matplotlib an
    ``ImportError`` (as every function here). A ``quadcart.QuadcartError`` for
    ``traj`` or ``unconstrained`` not a :class:`quadcart.Trajectory`;
    setpoints of the wrong shape, not real numbers or not finite; corridor
    widths of the wrong shape, not numbers (booleans, strings...), zero,
    negative or NaN (as for :func:`quadcart.plan`); ``samples`` not an
    integer in range.
    """
    traj = _trajectory("traj", traj)
    if unconstrained is not None:
        unconstrained = _trajectory("unconstrained", unconstrained)
    points = _array("waypoints", traj.waypoints if waypoints is None else waypoints, (None, 3), finite=True)
    if len(points) < 2:
        raise QuadcartError(f"`waypoints`: expected at least 2 setpoints, got {len(points)}")
    if not _is_integer(samples):
        raise QuadcartError(f"`samples`: expected an integer from 2 to {MAX_SAMPLES}, got {_type_name(samples)}")
    if not 2 <= samples <= MAX_SAMPLES:
        raise QuadcartError(f"`samples`: expected an integer from 2 to {MAX_SAMPLES}, got {int(samples)}")
    widths = _corridor_widths(traj.corridor if corridor is None else corridor, len(points) - 1)
    solids = _corridors(points, widths)

    blocks = [(traj, "", "with corridors" if solids else "trajectory")]
    if unconstrained is not None:
        blocks.append((unconstrained, "unconstrained ", "without corridors"))
    fig = _new_figure(10.0 * len(blocks), 9.0)
    outer = fig.add_gridspec(1, len(blocks))
    drawn = []
    for column, (path, prefix, title) in enumerate(blocks):
        times = np.linspace(0.0, path.duration, samples)
        drawn.append(_trajectory_block(fig, outer[column], path, points, solids, times, prefix, title))

    everything = np.vstack([points, *(positions for _, _, positions in drawn), *(np.vstack(s) for s in solids)])
    for ax3, axes, _ in drawn:
        _cube_limits(ax3, everything)
        for ax, projection in zip(axes, _PROJECTIONS):
            _fit(ax, everything, projection)
    return fig


# ---- tracking -----------------------------------------------------------------------------


def _flags(name: str, value: Any) -> NDArray[np.bool_]:
    """``value`` as a bool array ``(N,)``: booleans, or real numbers that are all 0 or 1."""
    given = np.asarray(value)
    if given.dtype.kind != "b":
        numbers = _array(name, given, (None,), finite=True)
        if not np.all((numbers == 0) | (numbers == 1)):
            index = int(np.argmax((numbers != 0) & (numbers != 1)))
            raise QuadcartError(f"`{name}`: expected booleans (or 0 and 1), got {numbers[index]:.6g} at [{index}]")
        return np.asarray(numbers == 1, dtype=np.bool_)
    if given.ndim != 1:
        raise QuadcartError(f"`{name}`: expected shape (N,), got {given.shape}")
    return given


def _stretches(flags: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` indices of each run of set ``flags``."""
    on = np.concatenate([[False], flags, [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def tracking(flight: TrackedFlight) -> _Figure:
    """A closed-loop flight: how well the reference was tracked, and at what cost.

    Left: the reference (line ``"reference"``) against the flown path of the
    centre of mass (line ``"flown"``, ``centre_of_mass``: the reference is for
    it) in 3D (axes ``"3d"``) and in x-y (axes ``"x-y"``), with the setpoints
    and corridors of ``flight.trajectory`` when the flight has one. Right,
    over time: the position error (axes ``"position error"``, m), the attitude
    error (``"attitude error"``, degrees), the motor commands ``u_in`` (axes
    ``"motor"``, lines ``"rotor 0"`` to ``"rotor 3"``) with each stretch of
    saturated allocation shaded (an ``axvspan`` with gid ``"saturated"`` from
    the first saturated step to the end of the last one's control period) and
    the cart angle (``"cart"``, rad). The title quotes ``flight.summary`` when
    present.

    Parameters
    ----------
    flight
        A :class:`quadcart.FlightResult` of :func:`quadcart.simulate`, or any
        object with the attributes of :class:`TrackedFlight`.

    Returns a :class:`matplotlib.figure.Figure`; without matplotlib an
    ``ImportError`` (as every function here). A ``quadcart.QuadcartError`` for
    ``flight`` without the attributes of :class:`TrackedFlight`; arrays of
    the wrong shape or length, not real numbers, or not finite; ``t`` not
    strictly increasing.
    """
    _attributes("flight", flight, TrackedFlight, "a quadcart.FlightResult")
    t = _times("t", flight.t)
    flown = _array("centre_of_mass", flight.centre_of_mass, (None, 3), finite=True)
    reference = _array("reference_position", flight.reference_position, (None, 3), finite=True)
    error = _array("tracking_error", flight.tracking_error, (None,), finite=True)
    attitude = _array("attitude_error", flight.attitude_error, (None,), finite=True)
    u_in = _array("u_in", flight.u_in, (None, 4), finite=True)
    saturated = _flags("saturated", flight.saturated)
    cart = _array("cart_angle", flight.cart_angle, (None,), finite=True)
    _same_length(
        t,
        centre_of_mass=flown,
        reference_position=reference,
        tracking_error=error,
        attitude_error=attitude,
        u_in=u_in,
        saturated=saturated,
        cart_angle=cart,
    )
    if len(t) == 0:
        raise QuadcartError("`flight`: has no samples")
    planned = getattr(flight, "trajectory", None)
    waypoints = planned.waypoints if isinstance(planned, Trajectory) else None
    solids: list[list[_Array]] = []
    if isinstance(planned, Trajectory) and waypoints is not None:
        solids = _corridors(waypoints, _corridor_widths(planned.corridor, len(waypoints) - 1))

    fig = _new_figure(14.0, 10.0)
    grid = fig.add_gridspec(4, 2, width_ratios=(1.0, 1.2))
    ax3 = _axes3d(fig, grid[0:2, 0], "3d")
    ax_xy = _axes2d(fig, grid[2:4, 0], "x-y", (0, 1))
    ax3.plot(reference[:, 0], reference[:, 1], reference[:, 2], color="C0", linestyle="--", label="reference")
    ax3.plot(flown[:, 0], flown[:, 1], flown[:, 2], color="C3", label="flown")
    ax_xy.plot(reference[:, 0], reference[:, 1], color="C0", linestyle="--", label="reference")
    ax_xy.plot(flown[:, 0], flown[:, 1], color="C3", label="flown")
    points = [reference, flown]
    if waypoints is not None:
        _setpoints(ax3, waypoints, (0, 1, 2))
        _setpoints(ax_xy, waypoints, (0, 1))
        _draw_corridors(ax3, [ax_xy], [(0, 1)], solids)
        points += [waypoints, *(np.vstack(s) for s in solids)]
    _cube_limits(ax3, np.vstack(points))
    ax_xy.legend(loc="best", fontsize=8)

    ax_err = fig.add_subplot(grid[0, 1], label="position error")
    ax_err.plot(t, error, color="C3")
    ax_err.set_ylabel("position error (m)")
    ax_att = fig.add_subplot(grid[1, 1], label="attitude error", sharex=ax_err)
    ax_att.plot(t, np.degrees(attitude), color="C4")
    ax_att.set_ylabel("attitude error (deg)")
    ax_motor = fig.add_subplot(grid[2, 1], label="motor", sharex=ax_err)
    for rotor in range(4):
        ax_motor.plot(t, u_in[:, rotor], color=_ROTOR_COLOURS[rotor], linewidth=0.9, label=f"rotor {rotor}")
    period = float(t[-1] - t[-2]) if len(t) > 1 else 0.0
    for n, (first, last) in enumerate(_stretches(saturated)):
        end = float(t[last + 1]) if last + 1 < len(t) else float(t[last]) + period
        span = ax_motor.axvspan(
            float(t[first]), end, color="C3", alpha=0.2, linewidth=0, label="saturated" if n == 0 else "_saturated"
        )
        span.set_gid("saturated")
    ax_motor.set_ylim(-0.02, 1.02)
    ax_motor.set_ylabel("$u_{in}$ (1)")
    ax_motor.legend(loc="upper right", fontsize=8, ncol=5)
    ax_cart = fig.add_subplot(grid[3, 1], label="cart", sharex=ax_err)
    ax_cart.plot(t, cart, color="C5")
    ax_cart.set_ylabel("cart angle γ (rad)")
    ax_cart.set_xlabel("t (s)")
    for ax in (ax_err, ax_att, ax_motor, ax_cart):
        ax.grid(True, alpha=0.3)
    if len(t) > 1:
        ax_err.set_xlim(float(t[0]), float(t[-1]))

    summary = getattr(flight, "summary", None)
    if isinstance(summary, Mapping):
        fig.suptitle(_summary_line(flight, summary), fontsize=10)
    return fig


def _summary_line(flight: object, summary: Mapping[str, Any]) -> str:
    parts = []
    scenario = getattr(flight, "scenario", None)
    if isinstance(scenario, Mapping) and scenario.get("name"):
        parts.append(str(scenario["name"]))
    for key, text, scale, unit in (
        ("tracking_rmse_m", "tracking rmse", 1e3, "mm"),
        ("tracking_max_m", "max", 1e3, "mm"),
        ("attitude_error_max_deg", "attitude error max", 1.0, "°"),
        ("corridor_violation_max_m", "corridor violation max", 1e3, "mm"),
        ("saturation_s", "saturated", 1.0, "s"),
    ):
        value = summary.get(key)
        if _is_real(value) and math.isfinite(number := float(cast(float, value))):
            parts.append(f"{text} {scale * number:.3g} {unit}")
    return ", ".join(parts)



_UNITS = (("_deg", "deg"), ("_pct", "%"), ("_m", "m"), ("_s", "s"))


def _with_unit(column: str) -> str:
    """A column's name with its unit, read from its suffix: ``tracking_rmse_m (m)``."""
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return f"{column} ({unit})"
    return column


def sweep(result: SweptCampaign, *, metric: str = "tracking_rmse_m") -> _Figure:
    """A Monte-Carlo campaign: how ``metric`` spreads over the runs, and what it follows.

    First (axes ``"histogram"``) the histogram of ``metric`` over the runs that flew;
    then one axes per perturbed input that varies over the campaign (labelled with its
    column, ``"controller.model_error.mass"``, ``"…centre_of_mass[0]"``; an input
    drawn with a zero spread is left out), ``metric`` against that input for each run
    that flew (a scatter with gid ``"flew"``), and the runs that failed as crosses
    along the bottom at their drawn value (gid ``"failed"``). Three axes to a row.
    The title counts the runs and the failures.

    Parameters
    ----------
    result
        A :class:`quadcart.SweepResult` of :func:`quadcart.sweep`, or any object with
        the attributes of :class:`SweptCampaign`.
    metric
        A numeric column of the table: a summary metric (``tracking_rmse_m``,
        ``attitude_error_max_deg``...) or a parameter's ``<name>.error_pct``.

    Returns a :class:`matplotlib.figure.Figure`. A ``quadcart.QuadcartError`` for
    ``result`` without the attributes of :class:`SweptCampaign`, a ``metric`` or
    drawn column that is not in the table, or columns of different lengths.
    """
    _attributes("result", result, SweptCampaign, "a quadcart.SweepResult")
    table = result.table
    if not isinstance(table, Mapping):
        raise QuadcartError(f"`result.table`: expected a dict of columns, got {_type_name(table)}")
    if not isinstance(metric, str) or metric not in table or metric in ("index", "seed", "error"):
        shown = repr(metric) if isinstance(metric, str) else _type_name(metric)
        raise QuadcartError(f"`metric`: {shown} is not a numeric column of the table")
    values = _array(metric, table[metric], (None,))
    if "error" in table:
        failed = np.asarray(table["error"]) != ""
        if failed.shape != values.shape:
            raise QuadcartError(f"`error`: has {failed.size} rows, `{metric}` has {len(values)}")
    else:
        failed = np.isnan(values)
    flew = ~failed & np.isfinite(values)
    inputs: list[tuple[str, _Array]] = []
    drawn_columns = result.drawn_columns
    if not _is_sequence(drawn_columns) or not all(isinstance(c, str) for c in drawn_columns):
        raise QuadcartError(f"`result.drawn_columns`: expected a list of column names, got {_type_name(drawn_columns)}")
    for column in drawn_columns:
        if column not in table:
            raise QuadcartError(f"`result.drawn_columns`: {column!r} is not a column of the table")
        drawn = _array(column, table[column], (None,))
        if len(drawn) != len(values):
            raise QuadcartError(f"`{column}`: has {len(drawn)} rows, `{metric}` has {len(values)}")
        finite = drawn[np.isfinite(drawn)]
        if len(finite) and finite.max() > finite.min():
            inputs.append((column, drawn))

    panels = 1 + len(inputs)
    columns = min(3, panels)
    rows = math.ceil(panels / columns)
    fig = _new_figure(4.2 * columns, 3.4 * rows)
    grid = fig.add_gridspec(rows, columns)
    ax_hist = fig.add_subplot(grid[0, 0], label="histogram")
    shown = values[flew]
    ax_hist.hist(shown, bins=int(np.clip(np.sqrt(len(shown)), 10, 50)), color="C0", alpha=0.8)
    ax_hist.set_xlabel(_with_unit(metric))
    ax_hist.set_ylabel("runs")
    for k, (column, drawn) in enumerate(inputs, start=1):
        ax = fig.add_subplot(grid[k // columns, k % columns], label=column)
        dots = ax.scatter(drawn[flew], values[flew], s=8, alpha=0.6, color="C0", linewidths=0, label="flew")
        dots.set_gid("flew")
        lost = failed & np.isfinite(drawn)
        if np.any(lost):
            crosses = ax.scatter(
                drawn[lost], np.full(int(np.count_nonzero(lost)), 0.03), marker="x", color="C3", s=16,
                transform=ax.get_xaxis_transform(), label="failed",
            )
            crosses.set_gid("failed")
            ax.legend(loc="upper right", fontsize=8)
        ax.set_xlabel(column)
        ax.set_ylabel(_with_unit(metric))
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    n_failed = int(np.count_nonzero(failed))
    fig.suptitle(
        f"{len(values)} runs ({n_failed} failed): {metric} over the runs that flew, and against each perturbed input",
        fontsize=10,
    )
    return fig
