"""Where the campaign finds the repository and the shared reference data."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
"""The repository's root."""

REFERENCE = REPO.parent / "shared" / "reference"
"""The reference data beside the repository (``../shared/reference``)."""
