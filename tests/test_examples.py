"""The scripts in examples/ run as a newcomer runs them, and type-check.

Each example runs in a subprocess (``python examples/x.py --duration short
--out x.png``, in a scratch directory) and must exit 0 and write a PNG;
``from_log.py`` reads a short log written by :func:`quadcart.simulate`.
``mypy --strict examples/`` checks them against the package's stubs.
"""

from __future__ import annotations

import importlib.util
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

import quadcart

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DPI = 40  # small pictures draw faster; the figures are the same


def run(script: str, *args: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Runs ``examples/<script>`` with ``args`` in ``cwd`` (so that nothing lands in the repository)."""
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script), *map(str, args)],
        cwd=cwd, capture_output=True, text=True, timeout=300, check=False,
    )


def assert_ran(result: subprocess.CompletedProcess[str]) -> None:
    assert result.returncode == 0, f"exit {result.returncode}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"


def assert_png(path: Path) -> None:
    """``path`` is a PNG with a header and a picture of a plausible size."""
    assert path.is_file(), f"{path} was not written"
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR", f"{path} is not a PNG"
    width, height = struct.unpack(">II", data[16:24])
    assert width >= 200 and height >= 200, (width, height)
    assert len(data) > 5_000  # more than an empty canvas
    assert data.endswith(b"IEND\xaeB`\x82")  # complete


@pytest.mark.parametrize(
    ("script", "args"),
    [
        ("identification.py", ["--duration", "2"]),
        ("corridor.py", ["--duration", "4"]),
    ],
)
def test_example_writes_its_figure(tmp_path: Path, script: str, args: list[str]) -> None:
    out = tmp_path / "figure.png"
    result = run(script, *args, "--out", out, "--dpi", str(DPI), cwd=tmp_path)
    assert_ran(result)
    assert_png(out)
    assert f"wrote {out}" in result.stdout


def test_closed_loop_prints_the_summary_and_writes_both_figures_and_the_log(tmp_path: Path) -> None:
    out, log = tmp_path / "flight.png", tmp_path / "flight.mcap"
    result = run("closed_loop.py", "--duration", "2", "--log", log, "--out", out, "--dpi", str(DPI), cwd=tmp_path)
    assert_ran(result)
    assert_png(out)
    assert_png(tmp_path / "flight-identification.png")  # the default name beside --out
    assert "cave exploration" in result.stdout and "tracking error" in result.stdout
    assert "max_thrust_over_mass" in result.stdout  # the parameter table
    assert log.is_file() and "/state" in quadcart.read_log(log)


def test_from_log_draws_a_log_written_by_simulate(tmp_path: Path) -> None:
    scenario = quadcart.Scenario.default().to_dict()
    scenario["duration"] = 2.0
    quadcart.simulate(scenario, log=tmp_path / "f.mcap")
    out = tmp_path / "log.png"
    result = run("from_log.py", tmp_path / "f.mcap", "--out", out, "--dpi", str(DPI), cwd=tmp_path)
    assert_ran(result)
    assert_png(out)
    assert "/estimator" in result.stdout


def test_from_log_without_a_log_says_how_to_make_one(tmp_path: Path) -> None:
    result = run("from_log.py", "--out", tmp_path / "log.png", cwd=tmp_path)  # default: ./flight.mcap
    assert result.returncode != 0
    assert "flight.mcap" in result.stderr
    assert "cargo run --release -- simulate" in result.stderr
    assert "examples/closed_loop.py --log flight.mcap" in result.stderr
    assert not (tmp_path / "log.png").exists()


def test_examples_pass_mypy_strict() -> None:
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed")
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "examples/"],
        cwd=EXAMPLES.parent, capture_output=True, text=True, timeout=300, check=False,
        env={**os.environ, "MYPY_FORCE_COLOR": "0"},
    )
    assert result.returncode == 0, result.stdout + result.stderr
