"""Cases of the closed loop: estimator, identify, controller, scenario, simulate.

Also the Python interrupt cases: SIGINT during an hour-long ``simulate`` and
during a ``plan`` with many corridor samples must raise ``KeyboardInterrupt``.
"""

from __future__ import annotations

import functools
import json
import os
import tempfile
from functools import partial
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

import quadcart as _quadcart

from .paths import REFERENCE, REPO
from .fields import field_cases
from .files import Files
from .harness import Case, Expect
from .values import Array, Choice, Dict, Flag, Float, Object, Kind, Target, mutate

# Called with deliberately wrong types, which the stubs would reject.
quadcart: Any = _quadcart


PROCESS_NOISE = {"omega": 0.1, "motor": 0.01}
MEASUREMENT_NOISE = {"gyro_std": 0.003, "accel_std": 0.05}
INITIAL_STD = {"motor_time_constant": 0.01}
INITIAL = {"max_thrust_over_mass": 20.0}
WARM_START = {"duration": 0.5, "settle": 0.1}
DIVERGES = ("gyro", "accel", "accel_z", "imu_position", "dt")
"""Rule 2: absurd finite values of these may make the filter diverge, a clear
runtime error (``EstimatorError: ... the filter diverged``)."""
STATE = {"position": [0.0, 0.0, 1.0], "velocity": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0],
         "omega": [0.0, 0.0, 0.0]}
REFERENCE_POINT = {"position": [0.0, 0.0, 1.0], "velocity": [0.1, 0.0, 0.0], "acceleration": [0.0, 0.0, 0.0],
                   "jerk": [0.0, 0.0, 0.0], "snap": [0.0, 0.0, 0.0], "yaw": 0.1, "yaw_rate": 0.0,
                   "yaw_acceleration": 0.0}
GAINS = {"position": {"natural_frequency": 4.0, "damping": 0.9}, "max_tilt": 0.6, "integral_limit": 2.0}


FILTER = {"motor_model": "exact", "cart_aware": False, "process_noise": PROCESS_NOISE,
          "measurement_noise": MEASUREMENT_NOISE, "initial_std": INITIAL_STD, "warm_start": WARM_START,
          "imu_position": [0.0, 0.0, 0.02], "lever_arm": "full", "frozen": ["motor_time_constant"]}
"""A valid ``filter=`` (quadcart.FilterConfig): its fields are mutated one by one in ``estimator_extra``."""


def _ekf_kinds() -> dict[str, Any]:
    return {
        "vehicle": Object(),
        "filter": Dict(FILTER, optional=True),
        "initial": Dict(INITIAL, optional=True),
    }


def _ekf_good(vehicle: quadcart.Vehicle) -> dict[str, Any]:
    return {"vehicle": vehicle, "filter": FILTER, "initial": INITIAL}


def estimator_targets(vehicle: quadcart.Vehicle, recording: Mapping[str, Any]) -> Iterator[Target]:
    kinds = _ekf_kinds()
    yield Target("estimator", "ParameterEkf", quadcart.ParameterEkf, _ekf_good(vehicle), kinds)
    ekf = quadcart.ParameterEkf(vehicle)
    hover = quadcart.hover_command(vehicle)
    good = {"gyro": [0.0, 0.01, 0.0], "accel_z": 9.81, "u_in": hover, "dt": 0.0045, "cart_angle": 0.0,
            "cart_rate": 0.0, "cart_acceleration": 0.0}
    update_kinds: dict[str, Kind] = {"gyro": Array(good["gyro"]), "accel_z": Float("any"), "u_in": Array(hover),
                    "dt": Float("positive"), "cart_angle": Float("any", optional=True),
                    "cart_rate": Float("any"), "cart_acceleration": Float("any")}
    yield Target("estimator", "ParameterEkf.update", ekf.update, good, update_kinds, diverges=DIVERGES)
    identify_good = {**recording, **_ekf_good(recording["vehicle"]), "commands": "issued"}
    identify_kinds: dict[str, Kind] = {
        "t": Array(recording["t"]), "gyro": Array(recording["gyro"], ndims=(2,)),
        "accel": Array(recording["accel"], ndims=(1, 2)), "u_in": Array(recording["u_in"], ndims=(2,)),
        "commands": Choice(("held", "issued")),
        **kinds,
    }
    yield Target("estimator", "identify", quadcart.identify, identify_good, identify_kinds, timeout=15.0,
                 diverges=DIVERGES)


def estimator_extra(vehicle: quadcart.Vehicle, recording: Mapping[str, Any]) -> Iterator[Case]:
    ekf = quadcart.ParameterEkf(vehicle)
    plain = {
        "ParameterEkf.estimate/valid": ekf.estimate,
        "ParameterEkf.properties/valid": lambda: (ekf.phase, ekf.omega, ekf.covariance, ekf.parameter_names),
    }
    for name, run in plain.items():
        yield Case(name, "estimator", run, "finite")
    t = np.asarray(recording["t"])
    rigid = {k: v for k, v in recording.items()}
    calls = {
        "identify/time_backwards": lambda: quadcart.identify(**{**rigid, "t": t[::-1].copy()}),
        "identify/time_repeated": lambda: quadcart.identify(**{**rigid, "t": np.zeros_like(t)}),
        "identify/cart_angle_without_cart_aware": lambda: quadcart.identify(**rigid, cart_angle=np.zeros_like(t)),
        "identify/cart_angle_wrong_length": lambda: quadcart.identify(**rigid, filter={"cart_aware": True},
                                                                      cart_angle=np.zeros(3)),
        "identify/single_sample": lambda: quadcart.identify(**{k: np.asarray(v)[:1] if k != "vehicle" else v
                                                              for k, v in rigid.items()}),
    }
    names = {"identify/time_backwards": ("`t`", "'t'"), "identify/time_repeated": ("`t`", "'t'"),
             "identify/cart_angle_without_cart_aware": ("cart_angle", "cart_aware"),
             "identify/cart_angle_wrong_length": ("cart_angle",), "identify/single_sample": ("`t`", "'t'")}
    for name, run in calls.items():
        expect: Expect = "either" if name.endswith("single_sample") else "error"
        yield Case(name, "estimator", run, expect, names=names[name])
    # Every field of filter= (their paths are the scenario's [estimator] table's), and initial=.
    yield from field_cases("ParameterEkf(filter)", "estimator", _ekf_with(vehicle, "filter"), FILTER)
    yield from field_cases("ParameterEkf(initial)", "estimator", _ekf_with(vehicle, "initial"), INITIAL,
                           root=("initial",))
    # Rule 3: a warm start of duration 0 is documented (it disables the warm start).
    yield Case("ParameterEkf/warm_start={duration: 0}", "estimator",
               lambda: quadcart.ParameterEkf(vehicle, filter={"warm_start": {"duration": 0}}), "finite")
    yield Case("identify/warm_start={duration: 0}", "estimator",
               lambda: quadcart.identify(**rigid, filter={"warm_start": {"duration": 0}}), "finite", timeout=15.0)


def _ekf_with(vehicle: Any, keyword: str) -> Callable[[Any], Any]:
    """``d -> ParameterEkf(vehicle, keyword=d)``."""
    return lambda d: quadcart.ParameterEkf(vehicle, **{keyword: d})


def controller_targets(vehicle: quadcart.Vehicle) -> Iterator[Target]:
    kinds: dict[str, Kind] = {"vehicle": Object(), "gains": Dict(GAINS, optional=True), "cart_aware": Flag(),
             "rate": Float("positive"), "motor_lag_compensation": Flag(optional=True)}
    yield Target("controller", "Controller", quadcart.Controller, {"vehicle": vehicle, "gains": GAINS, "rate": 222.0},
                 kinds)
    controller = quadcart.Controller(vehicle)
    good = {"state": STATE, "reference": REFERENCE_POINT, "cart_angle": 0.1, "cart_rate": 0.1,
            "cart_acceleration": 0.0}
    command_kinds: dict[str, Kind] = {"state": Dict(STATE), "reference": Dict(REFERENCE_POINT), "cart_angle": Float("any"),
                     "cart_rate": Float("any"), "cart_acceleration": Float("any")}
    yield Target("controller", "Controller.command", controller.command, good, command_kinds)


def controller_extra(vehicle: quadcart.Vehicle) -> Iterator[Case]:
    controller = quadcart.Controller(vehicle)

    def step_reset_step() -> Any:
        first = controller.command(STATE, REFERENCE_POINT)
        controller.reset()
        return first, controller.command(STATE, REFERENCE_POINT), controller.last

    yield Case("Controller.reset/valid", "controller", step_reset_step, "finite")
    yield Case("Controller.last/before_first", "controller", lambda: controller.last, "finite")
    # Issue #15: a controller stepped at a gigahertz is a mistake, not a rate.
    yield Case("Controller/rate=1e9", "controller", lambda: quadcart.Controller(vehicle, rate=1e9), "error",
               names=("rate",))
    yield from field_cases("Controller(gains)", "controller", lambda d: quadcart.Controller(vehicle, gains=d), GAINS)
    yield from field_cases("Controller.command(state)", "controller",
                           lambda d: controller.command(d, REFERENCE_POINT), STATE)
    yield from field_cases("Controller.command(reference)", "controller",
                           lambda d: controller.command(STATE, d), REFERENCE_POINT)


def short_scenario() -> dict[str, Any]:
    """The default mission cut to one simulated second."""
    scenario: dict[str, Any] = quadcart.Scenario.default().to_dict()
    scenario["duration"] = 1.0
    return scenario


MINIMAL = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1]]\n"
"""The smallest valid scenario text (docs/scenario.md): a trajectory's waypoints."""


def scenario_cases(files: Files) -> Iterator[Case]:
    default = quadcart.Scenario.default()
    plain = {"Scenario.default": quadcart.Scenario.default, "Scenario.to_dict": default.to_dict,
             "Scenario.to_toml": default.to_toml,
             "Scenario.from_toml_str(to_toml)": lambda: quadcart.Scenario.from_toml_str(default.to_toml()).to_dict()}
    for name, run in plain.items():
        yield Case(f"{name}/valid", "scenario", run, "finite")
    yield from field_cases("Scenario.from_dict", "scenario", quadcart.Scenario.from_dict, default.to_dict())
    texts = {
        "empty": ("", "either"), "garbage": ("this is = = not toml [", "error"),
        "unknown_key": ("bogus_key = 1\n", "error"), "deep_array": ("x = " + "[" * 20_000, "error"),
        "deep_table": ("x = " + "{a = " * 5_000 + "1" + "}" * 5_000, "error"),
        # The scalar fields come before the one required table, so that they are what is wrong.
        "nan_duration": ("duration = nan\n" + MINIMAL, "error"), "inf_settle": ("settle = inf\n" + MINIMAL, "error"),
        "huge_int_seed": ("seed = 99999999999999999999999\n" + MINIMAL, "error"),
        "nul_bytes": ("name = \"a\x00b\"\n" + MINIMAL, "either"),
        "duration_too_long": ("duration = 1e300\n" + MINIMAL, "error"),
    }
    names = {"garbage": ("line", "TOML", "toml"), "unknown_key": ("bogus_key",), "deep_array": ("x", "line", "deep", "nest"),
             "deep_table": ("x", "line", "deep", "nest"), "nan_duration": ("duration",), "inf_settle": ("settle",),
             "huge_int_seed": ("seed",), "duration_too_long": ("duration",), "empty": ("trajectory",),
             "nul_bytes": ("name", "line 1, column")}
    for label, (text, expect) in texts.items():
        yield Case(f"Scenario.from_toml_str/{label}", "scenario", partial(quadcart.Scenario.from_toml_str, text),
                   expect, names=names[label])  # type: ignore[arg-type]
    for label, value in (("bytes", b"seed = 1"), ("None", None), ("int", 1)):
        yield Case(f"Scenario.from_toml_str/{label}", "scenario", partial(quadcart.Scenario.from_toml_str, value),
                   "error", names=("text",), type_error_ok=True)
    toml = default.to_toml().encode()
    for label, path in {**files.damaged("scenario", toml, "toml"), **files.foreign("toml")}.items():
        yield _file_case("Scenario.from_toml", "scenario", quadcart.Scenario.from_toml, label, path)
    for label, path in {**files.damaged("vehicle", (REPO / "examples" / "prometheus.toml").read_bytes(), "toml")}.items():
        yield _file_case("Vehicle.from_toml", "vehicle", quadcart.Vehicle.from_toml, label, path)
    for label, path in files.foreign("vtoml").items():
        yield _file_case("Vehicle.from_toml", "vehicle", quadcart.Vehicle.from_toml, label, path)
    yield Case("Vehicle.from_toml/valid", "vehicle",
               lambda: quadcart.Vehicle.from_toml(REPO / "examples" / "prometheus.toml"), "finite")


def _file_case(func: str, area: str, call: Any, label: str, path: Path) -> Case:
    """A loader given a damaged or foreign file: a clear error naming it, or a finite result."""
    benign = label.startswith("flipped") or label == "empty" or label.startswith("truncated")
    expect = "either" if benign else "error"
    return Case(f"{func}/{label}", area, lambda: call(path), expect,  # type: ignore[arg-type]
                names=(path.name, "`path`"), os_error_ok=True)


def simulate_cases(files: Files) -> Iterator[Case]:
    scenario = short_scenario()
    yield Case("simulate/valid", "simulate", lambda: quadcart.simulate(scenario), "finite")
    yield Case("simulate(Scenario)/valid", "simulate",
               lambda: quadcart.simulate(quadcart.Scenario.from_dict(scenario)), "finite")
    yield Case("FlightResult/valid", "simulate",
               lambda: (lambda r: (r.summary, r.scenario, r.trajectory, len(r)))(quadcart.simulate(scenario)), "finite")
    bad_scenarios: dict[str, Any] = {"None": None, "int": 1, "str": "default", "list": [scenario], "empty_dict": {}}
    for label, value in bad_scenarios.items():
        expect: Expect = "either" if label == "empty_dict" else "error"
        yield Case(f"simulate/scenario={label}", "simulate", partial(quadcart.simulate, value),
                   expect, names=("scenario", "trajectory"), type_error_ok=True)
    wrong: tuple[tuple[str, float], ...] = (("duration", 1e300), ("duration", 3601.0), ("duration", float("nan")),
                                            ("seed", -1), ("settle", float("inf")))
    for field, number in wrong:
        bad = {**scenario, field: number}
        yield Case(f"simulate/{field}={number}", "simulate", partial(quadcart.simulate, bad), "error", names=(field,))
    logs = {"directory": files.root, "proc": Path("/proc/adversarial.mcap"),
            "missing_dir": files.root / "no" / "such" / "dir.mcap", "empty_str": ""}
    for label, path in logs.items():
        yield Case(f"simulate/log={label}", "simulate", partial(quadcart.simulate, scenario, log=path),
                   "error", names=(str(path), "log"), os_error_ok=True)
    not_paths: tuple[tuple[str, Any], ...] = (("int", 1), ("bytes", b"x.mcap"), ("list", ["x.mcap"]))
    for label, value in not_paths:
        yield Case(f"simulate/log={label}", "simulate", partial(quadcart.simulate, scenario, log=value),
                   "error", names=("log",), type_error_ok=True)
    yield Case("simulate/log=valid", "simulate",
               lambda: quadcart.simulate(scenario, log=files.path("simulate-valid.mcap")), "finite")


def interrupt_cases() -> Iterator[Case]:
    """SIGINT during long calls must raise KeyboardInterrupt promptly."""
    hour = {**short_scenario(), "duration": 3600.0}
    yield Case("simulate/SIGINT_during_hour", "interrupt", lambda: quadcart.simulate(hour), "interrupt",
               timeout=12.0, signal_after=0.7)
    # Rule 6: a plan within the documented bounds, 50 segments x 1000 corridor
    # samples = quadcart_planner::MAX_CORRIDOR_POINTS (50 000). Clarabel's setup
    # (about 1 s at this size) cannot be interrupted, its iterations can: SIGINT
    # after 0.3 s, KeyboardInterrupt within 3 s of it; 30 s overall, so that a
    # loaded machine does not turn an ignored SIGINT into a hang.
    waypoints = np.random.default_rng(15).uniform(0.0, 10.0, (51, 3))
    yield Case("plan/SIGINT_during_corridor_solve", "interrupt",
               lambda: quadcart.plan(waypoints, durations=np.full(50, 2.0), corridor=0.5, corridor_samples=1000),
               "interrupt", timeout=30.0, signal_after=0.3, interrupt_latency=3.0)


def _extract_reference_flight(out: Path) -> None:
    """The first 5 s of rotorpy's ``takeoff_circle`` flight into ``out`` (``.npz``)."""
    flights = json.loads((REFERENCE / "identification_rotorpy.json").read_text())["flights"]
    flight = flights["takeoff_circle"] if "takeoff_circle" in flights else next(iter(flights.values()))
    t = np.asarray(flight["t"], dtype=float)
    n = int(np.searchsorted(t, t[0] + 5.0))
    arrays = {key: np.asarray(flight[key], dtype=float)[:n] for key in ("t", "gyro", "accel", "u_in")}
    np.savez(out, vehicle=np.array(json.dumps(flight["vehicle_guess"])), **arrays)  # type: ignore[arg-type]


@functools.lru_cache(maxsize=1)
def _reference_flight() -> dict[str, Any]:
    """The reference flight's first seconds, parsed in a forked child: the 6 MB
    JSON would leave the parent 150 MB larger, and every fork slower."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "flight.npz"
        pid = os.fork()
        if pid == 0:
            try:
                _extract_reference_flight(out)
            finally:
                os._exit(0)
        os.waitpid(pid, 0)
        with np.load(out) as data:
            flight: dict[str, Any] = {key: data[key].copy() for key in ("t", "gyro", "accel", "u_in")}
            flight["vehicle"] = json.loads(str(data["vehicle"]))
    return flight


def load_recording(seconds: float = 4.5) -> dict[str, Any]:
    """The first seconds of a reference flight (rotorpy, independent of quadcart)."""
    flight = _reference_flight()
    n = int(np.searchsorted(flight["t"], flight["t"][0] + seconds))
    recording: dict[str, Any] = {key: flight[key][:n] for key in ("t", "gyro", "accel", "u_in")}
    recording["vehicle"] = quadcart.Vehicle.from_dict(flight["vehicle"])
    return recording


def cases(vehicle: quadcart.Vehicle, files: Files) -> Iterator[Case]:
    recording = load_recording()
    for target in (*estimator_targets(vehicle, recording), *controller_targets(vehicle)):
        yield from mutate(target)
    yield from estimator_extra(vehicle, recording)
    yield from controller_extra(vehicle)
    yield from scenario_cases(files)
    yield from simulate_cases(files)
    yield from interrupt_cases()
