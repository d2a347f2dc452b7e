"""MCAP flight logs, read with the independent ``mcap`` reader from PyPI.

The default mission is flown shortened, once through ``quadcart.simulate(...,
log=...)`` and once with the ``quadcart`` command (``QUADCART_BIN``, set by
``scripts/test``): both files must be identical, carry every topic with the
listed schemas and encodings at the configured rates, and their ``/state``
positions must be the ``FlightResult``'s.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart

mcap_reader = pytest.importorskip("mcap.reader")

DURATION = 4.0

TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/pose/true": "foxglove.PoseInFrame",
    "/pose/reference": "foxglove.PoseInFrame",
    "/plan/path": "foxglove.PosesInFrame",
    "/plan/scene": "foxglove.SceneUpdate",
    "/vehicle/scene": "foxglove.SceneUpdate",
    "/state": "quadcart.State",
    "/imu": "quadcart.Imu",
    "/command": "quadcart.Command",
    "/estimator": "quadcart.Estimator",
    "/metrics": "quadcart.Metrics",
}


def scenario() -> dict[str, Any]:
    s = quadcart.Scenario.default().to_dict()
    s["duration"] = DURATION
    return s


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> tuple[quadcart.FlightResult, Path]:
    path = tmp_path_factory.mktemp("log") / "flight.mcap"
    result = quadcart.simulate(scenario(), log=path)
    return result, path


def read(path: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, tuple[str, str, str]], dict[str, dict[str, str]]]:
    messages: dict[str, list[tuple[int, Any]]] = {}
    channels: dict[str, tuple[str, str, str]] = {}
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            channels[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            messages.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    with path.open("rb") as f:
        metadata = {m.name: dict(m.metadata) for m in mcap_reader.make_reader(f).iter_metadata()}
    return messages, channels, metadata


def test_every_topic_with_its_schema_and_encoding(flown: tuple[quadcart.FlightResult, Path]) -> None:
    _, path = flown
    messages, channels, metadata = read(path)
    assert set(channels) == set(TOPICS)
    for topic, name in TOPICS.items():
        assert channels[topic] == (name, "jsonschema", "json"), topic
    assert set(metadata) == {"scenario", "summary"}
    summary = json.loads(metadata["summary"]["json"])
    assert summary["sim_s"] == DURATION
    assert "wall_s" not in summary  # nothing from the wall clock in the file


def test_message_counts_match_the_rates(flown: tuple[quadcart.FlightResult, Path]) -> None:
    _, path = flown
    messages, _, _ = read(path)
    logging = quadcart.Scenario.default().to_dict()["logging"]
    control = 222.0
    for topic, group in [("/state", "state"), ("/tf", "state"), ("/metrics", "state"), ("/imu", "imu"), ("/command", "command"), ("/estimator", "estimator")]:
        rate = min(logging[group], control)
        expected = int(np.floor(DURATION * rate + 1e-9)) + 1
        assert abs(len(messages[topic]) - expected) <= 1, (topic, len(messages[topic]), expected)
    for topic in ["/plan/path", "/plan/scene", "/vehicle/scene"]:
        assert len(messages[topic]) == 1
    # Log times are simulated time, in order, and equal to the body's timestamp.
    for log_time, body in messages["/imu"]:
        stamp = body["timestamp"]
        assert log_time == stamp["sec"] * 1_000_000_000 + stamp["nsec"]


def test_state_positions_are_the_flight_results(flown: tuple[quadcart.FlightResult, Path]) -> None:
    result, path = flown
    messages, _, _ = read(path)
    t = result.t
    matched = 0
    for log_time, body in messages["/state"]:
        k = int(np.argmin(np.abs(t - log_time * 1e-9)))
        assert abs(t[k] - log_time * 1e-9) < 1e-9
        p = body["position"]
        np.testing.assert_array_equal([p["x"], p["y"], p["z"]], result.position[k])
        q = body["attitude"]
        np.testing.assert_array_equal([q["w"], q["x"], q["y"], q["z"]], result.attitude[k])
        assert body["cart_angle"] == result.cart_angle[k]
        matched += 1
    assert matched == len(messages["/state"]) > 150


def quadcart_bin() -> str | None:
    return os.environ.get("QUADCART_BIN")


@pytest.mark.skipif(quadcart_bin() is None, reason="QUADCART_BIN (the quadcart command) not set")
def test_the_command_writes_the_same_file(flown: tuple[quadcart.FlightResult, Path], tmp_path: Path) -> None:
    _, path = flown
    out = tmp_path / "cli.mcap"
    done = subprocess.run(
        [str(quadcart_bin()), "simulate", "--duration", str(DURATION), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["sim_s"] == DURATION
    assert out.read_bytes() == path.read_bytes()


def test_read_log_matches_the_flight_result(flown: tuple[quadcart.FlightResult, Path]) -> None:
    result, path = flown
    log = quadcart.read_log(path)
    assert set(log) == set(TOPICS)
    state = log["/state"]
    n = len(state["t"])
    assert state["position"].shape == (n, 3) and state["attitude"].shape == (n, 4)
    assert state["motor"].shape == (n, 4) and state["cart_angle"].shape == (n,)
    k = np.searchsorted(result.t, state["t"] - 1e-6)
    np.testing.assert_allclose(result.t[k], state["t"], atol=1e-9)
    np.testing.assert_array_equal(state["position"], result.position[k])
    np.testing.assert_array_equal(state["attitude"], result.attitude[k])
    imu = log["/imu"]
    k = np.searchsorted(result.t, imu["t"] - 1e-6)
    np.testing.assert_array_equal(imu["gyro"], result.imu_gyro[k])
    np.testing.assert_array_equal(imu["accel"], result.imu_accel[k])
    command = log["/command"]
    k = np.searchsorted(result.t, command["t"] - 1e-6)
    np.testing.assert_array_equal(command["u_in"], result.u_in[k])
    # A flag is a bool array, as in the flight result.
    assert command["saturated"].dtype == np.bool_
    np.testing.assert_array_equal(command["saturated"], result.saturated[k])
    estimator = log["/estimator"]
    k = np.searchsorted(result.t, estimator["t"] - 1e-6)
    for j, name in enumerate(result.parameter_names):
        np.testing.assert_array_equal(estimator[f"parameters.{name}"], result.estimate[k, j])


def test_read_log_of_a_truncated_file_keeps_the_intact_prefix(
    flown: tuple[quadcart.FlightResult, Path], tmp_path: Path
) -> None:
    _, path = flown
    whole = quadcart.read_log(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.warns(UserWarning, match="cut.mcap"):
        part = quadcart.read_log(cut)
    imu = part["/imu"]
    n = len(imu["t"])
    assert 222 <= n < len(whole["/imu"]["t"])
    # Exactly the first n samples, unchanged.
    np.testing.assert_array_equal(imu["t"], whole["/imu"]["t"][:n])
    np.testing.assert_array_equal(imu["gyro"], whole["/imu"]["gyro"][:n])


def test_read_log_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nowhere.mcap") as missing:
        quadcart.read_log(tmp_path / "nowhere.mcap")
    assert missing.value.path == str(tmp_path / "nowhere.mcap")
    not_a_log = tmp_path / "text.mcap"
    not_a_log.write_text("this is not an MCAP file\n" * 20)
    with pytest.raises(quadcart.LogError, match="text.mcap") as foreign:
        quadcart.read_log(not_a_log)
    assert foreign.value.path == str(not_a_log)
    assert foreign.value.field is None


def test_the_foxglove_layout_names_what_the_log_has(
    flown: tuple[quadcart.FlightResult, Path], repo_root: Path
) -> None:
    _, path = flown
    messages, _, _ = read(path)
    layout = json.loads((repo_root / "docs" / "foxglove-layout.json").read_text())
    paths = [
        p["value"]
        for panel in layout["configById"].values()
        for p in panel.get("paths", [])
    ]
    topics = [panel["topicPath"] for panel in layout["configById"].values() if "topicPath" in panel]
    topics += list(layout["configById"]["3D!quadcart"]["topics"])
    assert len(paths) >= 10
    for value in paths:
        topic, _, field = value.partition(".")
        body = messages[topic][-1][1]
        for key in field.split("."):
            name, _, index = key.partition("[")
            assert name in body, (value, sorted(body))
            body = body[name]
            if index:
                body = body[int(index.rstrip("]"))]
        assert isinstance(body, (int, float)), value
    for topic in topics:
        assert topic in messages, topic


def test_ctrl_c_stops_a_long_simulate_promptly_and_finishes_its_log(tmp_path: Path) -> None:
    # The run releases the GIL; it used to ignore Ctrl-C until the end of the flight.
    import _thread
    import threading
    import time

    long = quadcart.Scenario.default().to_dict()
    long["duration"] = 3600.0
    path = tmp_path / "interrupted.mcap"
    timer = threading.Timer(0.5, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            quadcart.simulate(long, log=path)
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 5.0
    with path.open("rb") as f:
        summary = mcap_reader.make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 0
    # Cut short: far less than the hour of flight was simulated (log times in ns).
    assert summary.statistics.message_end_time < 600e9
    with path.open("rb") as f:
        names = {m.name for m in mcap_reader.make_reader(f).iter_metadata()}
    assert "summary" in names
