"""The README's Python examples run as written (its Rust ones are doctests of
quadcart-sim): every ``python`` block, in order, in one namespace, in a fresh
directory where ``flight.ulg`` is the shared real PX4 flight."""

import re
import shutil
from pathlib import Path
from typing import Any

import pytest

BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def test_the_readme_python_examples_run(
    repo_root: Path, shared: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    blocks = BLOCK.findall((repo_root / "README.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 5, "the README's Python examples were not found"
    shutil.copy(shared / "reference" / "px4_real_quad.ulg", tmp_path / "flight.ulg")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, Any] = {}
    for number, block in enumerate(blocks, start=1):
        exec(compile(block, f"README.md, Python example {number}", "exec"), namespace)
    assert (tmp_path / "flight.mcap").stat().st_size > 0
    printed = capsys.readouterr().out
    # What the comments beside the prints promise.
    assert "Vehicle(mass=1.65 kg, body_mass=1.45 kg, rotors=4, cart=0.2 kg on a 0.35 m ring)" in printed
    assert "`q`: expected shape (4,) or (N, 4), got (3, 3)" in printed
    assert namespace["ekf"].phase == "tracking"
    assert namespace["report"]["feasible"]
