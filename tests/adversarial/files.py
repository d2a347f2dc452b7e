"""Damaged, truncated, empty and foreign files, made once per campaign.

:class:`Files` owns a temporary directory. ``Files.damaged(label, data, ext)``
writes empty, truncated (at several offsets) and byte-flipped copies of a
valid file; ``Files.foreign(ext)`` writes files of another kind under the
same extension: a PNG, an ELF executable, random bytes, JSON, text, an MCAP
not written by quadcart (written with the ``mcap`` package), a directory and
a path that does not exist.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

PNG = b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\rIHDR" + bytes(17)


def _offsets(size: int) -> list[int]:
    """Where to cut a file of ``size`` bytes: the magic, headers, middle, end."""
    cuts = {1, 7, 8, 16, 64, 200, size // 3, size // 2, size - 64, size - 9, size - 1}
    return sorted(c for c in cuts if 0 < c < size)


def _foreign_mcap(path: Path, topic: str) -> None:
    """An MCAP of someone else's: JSON messages, its own schema."""
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="adversarial")
        schema = writer.register_schema(name="Foreign", encoding="jsonschema", data=b'{"type": "object"}')
        channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
        for i in range(10):
            writer.add_message(channel, log_time=i * 1000, publish_time=i * 1000, data=b'{"x": [1, 2]}')
        writer.finish()  # type: ignore[no-untyped-call]


class Files:
    """A temporary directory of damaged and foreign files."""

    def __init__(self) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="quadcart-adversarial-"))

    def path(self, name: str) -> Path:
        return self.root / name

    def write(self, name: str, data: bytes) -> Path:
        path = self.root / name
        path.write_bytes(data)
        return path

    def damaged(self, label: str, data: bytes, ext: str) -> dict[str, Path]:
        """Empty, truncated and byte-flipped copies of ``data``."""
        out = {"empty": self.write(f"{label}-empty.{ext}", b"")}
        for cut in _offsets(len(data)):
            out[f"truncated@{cut}"] = self.write(f"{label}-cut{cut}.{ext}", data[:cut])
        for where in (len(data) // 4, len(data) // 2, len(data) - 40, 30):
            flipped = bytearray(data)
            for i in range(where, min(where + 8, len(data))):
                flipped[i] ^= 0xFF
            out[f"flipped@{where}"] = self.write(f"{label}-flip{where}.{ext}", bytes(flipped))
        return out

    def foreign(self, ext: str) -> dict[str, Path]:
        """Files of another kind named ``*.{ext}``, a directory and a missing path."""
        rng = np.random.default_rng(15)
        out = {
            "png": self.write(f"picture.{ext}", PNG),
            "elf": self.write(f"program.{ext}", Path("/bin/true").read_bytes()),
            "random": self.write(f"random.{ext}", rng.bytes(4096)),
            "json": self.write(f"data.{ext}", b'{"body": {"mass": 1.0}}'),
            "text": self.write(f"text.{ext}", "not a log\n".encode() * 10),
            "nul": self.write(f"zeros.{ext}", bytes(4096)),
        }
        for topic in ("/foreign", "/imu"):
            name = f"foreign{topic.replace('/', '-')}.{ext}"
            _foreign_mcap(self.root / name, topic)
            out[f"mcap{topic.replace('/', '_')}"] = self.root / name
        directory = self.root / f"directory.{ext}"
        directory.mkdir(exist_ok=True)
        out["directory"] = directory
        out["missing"] = self.root / f"does-not-exist.{ext}"
        return out

    def cleanup(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)
