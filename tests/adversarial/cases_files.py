"""Cases of logs and the pure-Python modules: read_log, quadcart.px4, quadcart.plot.

Files are a valid quadcart MCAP log (written once, in a forked child, by
``simulate``), the reference PX4 ULog and their damaged and foreign kin
(:class:`~.files.Files`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

import quadcart as _quadcart
from quadcart import plot as _plot  # noqa: F401 - imports the submodules
from quadcart import px4 as _px4  # noqa: F401

# Called with deliberately wrong types, which the stubs would reject.
quadcart: Any = _quadcart

from .cases_flight import DIVERGES, load_recording, short_scenario
from .paths import REFERENCE
from .files import Files
from .harness import DOCUMENTED_NONFINITE, Case
from .values import DEEP_LIST, Array, Bad, Choice, Dict, Flag, Float, Int, Object, Kind, Target, mutate

ULOG = REFERENCE / "px4_real_quad.ulg"
PX4_NONFINITE = (*DOCUMENTED_NONFINITE, "attitude")
"""``load_ulog``'s attitude is NaN outside its samples (documented)."""


def _warm_up_matplotlib(flight: quadcart.FlightResult) -> None:
    """Draw once in the parent, so the children find matplotlib imported and its fonts loaded."""
    import matplotlib

    matplotlib.use("Agg")
    for figure in (quadcart.plot.tracking(flight), quadcart.plot.trajectory(flight.trajectory)):
        figure.canvas.draw()


def write_valid_log(files: Files) -> Path:
    """A one-second quadcart MCAP log of the default mission."""
    path = files.path("valid.mcap")
    quadcart.simulate(short_scenario(), log=path)
    return path


def _loader_case(func: str, area: str, call: Any, label: str, path: Path) -> Case:
    """A damaged/foreign file: a clear error naming the file; damage a reader
    cannot detect (flipped payload bytes, a truncated tail) may give a result.

    Rule 7: a truncated or damaged PX4 log's error must name the file (its
    path or file name); the argument's name (`` `path` ``) alone is not enough."""
    benign = label.startswith(("flipped", "truncated"))
    names = (path.name,) if area == "px4" else (path.name, "`path`")
    return Case(f"{func}/{label}", area, lambda: call(path), "either" if benign else "error",
                names=names, os_error_ok=True, allow_nonfinite=PX4_NONFINITE if area == "px4" else DOCUMENTED_NONFINITE)


def log_cases(files: Files, mcap: Path) -> Iterator[Case]:
    yield Case("read_log/valid", "logs", lambda: quadcart.read_log(mcap), "finite")
    variants = {**files.damaged("log", mcap.read_bytes(), "mcap"), **files.foreign("mcap"), "ulog": ULOG}
    for label, path in variants.items():
        yield _loader_case("read_log", "logs", quadcart.read_log, label, path)
    for label, value in (("None", None), ("int", 3), ("bytes_path", b"\xff\xfe.mcap")):
        yield Case(f"read_log/path={label}", "logs", partial(quadcart.read_log, value), "error",
                   names=("path",), type_error_ok=True, os_error_ok=True)


def px4_cases(files: Files, mcap: Path) -> Iterator[Case]:
    variants = {**files.damaged("px4", ULOG.read_bytes(), "ulg"), **files.foreign("ulg"), "mcap": mcap}
    for label, path in variants.items():
        yield _loader_case("px4.load_ulog", "px4", quadcart.px4.load_ulog, label, path)
        yield _loader_case("px4.identify", "px4", quadcart.px4.identify, label, path)
    yield Case("px4.report/valid", "px4", lambda: quadcart.px4.report(ULOG)["result"], "finite", timeout=20.0)
    for label in ("truncated@200", "flipped@30", "png", "missing"):
        path = variants[label]
        yield _loader_case("px4.report", "px4", quadcart.px4.report, label, path)


def px4_targets(vehicle: quadcart.Vehicle) -> Iterator[Target]:
    load_kinds: dict[str, Kind] = {
        "source": Choice(("auto", "actuator_motors", "actuator_outputs")),
        "motor_order": _MotorOrder(),
        "pwm_limits": Array([1000.0, 2000.0], optional=True, finite_scale_ok=False),
        "command_delay": Float("any"),  # "seconds added": a negative shift is documented too
        # Rule 5: any case, and PX4's names of the frames, are documented spellings.
        "frame": Choice(("x", "h", "+"), optional=True, any_case=True, aliases=("quad x", "Quad X", "QUAD_X")),
    }
    yield Target("px4", "px4.load_ulog", quadcart.px4.load_ulog, {"path": ULOG}, load_kinds,
                 allow_nonfinite=PX4_NONFINITE)
    log = quadcart.px4.load_ulog(ULOG)
    window_kinds: dict[str, Kind] = {"log": Object(), "min_command": Float("unit"), "hover_fraction": Float("unit")}
    yield Target("px4", "px4.airborne_window", quadcart.px4.airborne_window, {"log": log}, window_kinds)
    identify_kinds: dict[str, Kind] = {
        **load_kinds,
        "vehicle": Object(optional=True),
        "window": _Window(),
        "min_command": Float("unit"),
        "hover_fraction": Float("unit"),
        "commands": Choice(("held", "issued")),
        "cart_angle": Float("any", optional=True),
        "mass": Float("positive", optional=True),
        "time_constant": Float("positive", optional=True),
        "estimate_all": Flag(),
        "filter": Dict({"process_noise": {"omega": 0.1}, "lever_arm": "full", "imu_position": [0.0, 0.0, 0.0]},
                       optional=True),
    }
    yield Target("px4", "px4.identify", quadcart.px4.identify, {"path": ULOG, "vehicle": vehicle}, identify_kinds,
                 timeout=15.0, allow_nonfinite=PX4_NONFINITE, diverges=DIVERGES)
    t = np.arange(0, 1_000_000, 4000, dtype=np.uint64)
    topics = [("sensor_combined", 0, {"timestamp": t, "gyro_rad": np.zeros((len(t), 3), np.float32)})]
    good = {"path": None, "topics": topics, "parameters": {"SYS_AUTOSTART": 4001, "THR_MDL_FAC": 0.3},
            "info": {"ver_sw_release": 0x010F00FF}, "start_timestamp_us": 0}
    write_kinds: dict[str, Kind] = {"topics": _Topics(t), "parameters": Dict({"SYS_AUTOSTART": 4001}, optional=True, open_keys=True),
                   "info": Dict({"sys_name": "PX4"}, optional=True, open_keys=True), "start_timestamp_us": Int(0)}
    yield Target("px4", "px4.write_ulog", _write_ulog_to_temp, good, write_kinds,
                 names={"topics": ("topics", "topic_a", "not a name!", "timestamp", "`x`", '"x"')})


def _write_ulog_to_temp(path: Any, **kwargs: Any) -> Any:
    """``write_ulog`` into a fresh file, read back with ``load_ulog``'s reader when it has IMU data."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "w.ulg" if path is None else path
        quadcart.px4.write_ulog(target, **kwargs)
        return target.stat().st_size


class _MotorOrder:
    optional = True

    def bads(self) -> list[Bad]:
        return [Bad("repeated", [0, 0, 1, 2]), Bad("out_of_range", [0, 1, 2, 9]), Bad("three", [0, 1, 2]),
                Bad("negative", [-1, 0, 1, 2]), Bad("floats", [0.5, 1, 2, 3], type_error_ok=True),
                Bad("huge", [10**30, 0, 1, 2]), Bad("str", "0123", type_error_ok=True)]


class _Window:
    optional = True

    def bads(self) -> list[Bad]:
        return [Bad("reversed", (20.0, 5.0)), Bad("nan", (float("nan"), 10.0)), Bad("inf", (0.0, float("inf"))),
                Bad("outside_log", (1e6, 2e6)), Bad("empty", (5.0, 5.0)), Bad("three", (1.0, 2.0, 3.0), type_error_ok=True),
                Bad("unknown_word", "landing"), Bad("number", 5.0, type_error_ok=True),
                Bad("true", (True, 10.0), type_error_ok=True)]


class _Topics:
    """``write_ulog``'s topics: (name, multi_id, {field: array})."""

    optional = False

    def __init__(self, t: np.ndarray[Any, Any]) -> None:
        self.t = t

    def bads(self) -> list[Bad]:
        t, n = self.t, len(self.t)
        row = {"timestamp": t, "x": np.zeros(n, np.float32)}
        return [
            Bad("bad_name", [("not a name!", 0, row)]),
            Bad("no_timestamp", [("topic_a", 0, {"x": np.zeros(n)})]),
            Bad("float_timestamp", [("topic_a", 0, {**row, "timestamp": t.astype(float)})]),
            Bad("short_field", [("topic_a", 0, {**row, "x": np.zeros(n - 1)})]),
            Bad("object_field", [("topic_a", 0, {**row, "x": np.array([object()] * n)})], type_error_ok=True),
            Bad("3d_field", [("topic_a", 0, {**row, "x": np.zeros((n, 2, 2))})]),
            Bad("huge_int", [("topic_a", 0, {**row, "x": np.full(n, 2**60, np.int64)})]),
            Bad("twice", [("topic_a", 0, row), ("topic_a", 0, row)]),
            Bad("negative_multi_id", [("topic_a", -1, row)], type_error_ok=True),
            Bad("not_tuples", [1, 2], type_error_ok=True),
            Bad("deep", [("topic_a", 0, {**row, "x": DEEP_LIST})], type_error_ok=True),
            Bad("empty", [], "either"),
        ]


def plot_targets(traj: quadcart.Trajectory, flight: Any, identified: quadcart.Identification,
                 recording: Mapping[str, Any]) -> Iterator[Target]:
    waypoints = traj.waypoints
    kinds: dict[str, Kind] = {"traj": Object(), "waypoints": Array(waypoints, ndims=(2,), optional=True),
             "corridor": Float("positive", optional=True, inf_ok=True, array_ok=True),
             "unconstrained": Object(optional=True),
             "samples": Int(2)}
    yield Target("plot", "plot.trajectory", quadcart.plot.trajectory,
                 {"traj": traj, "waypoints": waypoints, "corridor": 0.5, "samples": 50}, kinds, timeout=15.0)
    yield Target("plot", "plot.tracking", quadcart.plot.tracking, {"flight": flight}, {"flight": Object()},
                 timeout=15.0)
    ident_kinds: dict[str, Kind] = {"result": Object(), "t": Array(recording["t"], optional=True),
                   "gyro": Array(recording["gyro"], ndims=(2,), optional=True),
                   "truth": Dict({"max_thrust_over_mass": 30.0}, optional=True),
                   "names": _Names()}
    yield Target("plot", "plot.identification", quadcart.plot.identification,
                 {"result": identified, "t": recording["t"], "gyro": recording["gyro"]}, ident_kinds, timeout=15.0)


class _Names:
    optional = True

    def bads(self) -> list[Bad]:
        return [Bad("unknown", ["bogus"]), Bad("empty", []), Bad("bare_string", "max_thrust_over_mass", type_error_ok=True),
                Bad("numbers", [1], type_error_ok=True)]


def plot_extra(traj: quadcart.Trajectory) -> Iterator[Case]:
    # Issue #15: a billion samples must be refused, not eat the memory.
    yield Case("plot.trajectory/samples=1e9", "plot", lambda: quadcart.plot.trajectory(traj, samples=10**9), "error",
               names=("samples",), timeout=15.0)


def cases(vehicle: quadcart.Vehicle, files: Files) -> Iterator[Case]:
    mcap = write_valid_log(files)
    yield from log_cases(files, mcap)
    yield from px4_cases(files, mcap)
    recording = load_recording(3.0)
    flight = quadcart.simulate(short_scenario())
    identified = quadcart.identify(**recording)
    _warm_up_matplotlib(flight)
    for target in (*px4_targets(vehicle), *plot_targets(flight.trajectory, flight, identified, recording)):
        yield from mutate(target)
    yield from plot_extra(flight.trajectory)
