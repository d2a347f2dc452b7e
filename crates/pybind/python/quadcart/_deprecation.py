"""One rule for renamed and reordered Python API: the old spelling keeps working for one release and warns.

Every change of a public name, keyword or argument order goes through
:func:`renamed`, so a user sees one kind of warning (:class:`FutureWarning`,
shown by default, unlike :class:`DeprecationWarning`) that names the new
spelling and the release that drops the old one.
"""

from __future__ import annotations

import warnings

REMOVED_IN = "0.2"
"""The release that drops the spellings deprecated in 0.1 (the next one)."""


def renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is now spelled ``new`` (both as the user writes them, e.g. ``identify(t, ..., vehicle)``).

    ``stacklevel`` 3 points the warning at the caller of the public function
    that calls this.
    """
    warnings.warn(
        f"{old} is deprecated and will be removed in quadcart {REMOVED_IN}: use {new}",
        FutureWarning,
        stacklevel=stacklevel,
    )
