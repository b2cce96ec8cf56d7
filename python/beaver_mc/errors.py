"""The exceptions of beaver_mc.

Every error of the engine arrives as one of these, with the engine's one-line message
(the command line's, without its command-line advice) and the error's fields as
attributes. Bad input never crashes the interpreter.

=====================  ====================================  ===========================
class                  raised for                            also an instance of
=====================  ====================================  ===========================
``SpecError``          a bad setting or campaign key         ``ValueError``
``TrimError``          no steady flight at the condition     ``ValueError``
``DatasetDamaged``     a dataset part not as its marker      ``BeaverError``
``DatasetIncomplete``  analysing before every block is in    ``BeaverError``
``DatasetExists``      ``run`` into a dataset, no resume     ``FileExistsError``
``DatasetConflict``    a folder holding another campaign     ``ValueError``
``FormatError``        a file whose bytes cannot be decoded  ``ValueError``
``BeaverOSError``      reading or writing failed             ``OSError``
=====================  ====================================  ===========================

``SpecError.key`` is the key path at fault (``"campaign.replicates"``, ``"speed"``), or
None for the file as a whole; ``.file`` names the campaign file or the call.
"""

from __future__ import annotations

__all__ = [
    "BeaverError",
    "SpecError",
    "TrimError",
    "DatasetDamaged",
    "DatasetIncomplete",
    "DatasetExists",
    "DatasetConflict",
    "FormatError",
    "BeaverOSError",
]


class BeaverError(Exception):
    """Base class of every beaver_mc error. ``kind`` names the engine's error kind."""

    kind: str = ""


class SpecError(BeaverError, ValueError):
    """A setting or campaign key is bad: ``key`` names it, ``file`` the file or call."""

    key: str | None = None
    file: str | None = None


class TrimError(BeaverError, ValueError):
    """The requested steady flight condition cannot be trimmed."""

    file: str | None = None
    cell: int | None = None


class DatasetDamaged(BeaverError):
    """A dataset's committed part differs from its marker: ``problems`` lists why."""

    dir: str | None = None
    problems: list[str] = []


class DatasetIncomplete(BeaverError):
    """Not every block is committed (``committed`` of ``total``): run it again with
    ``resume=True``, or analyse with ``allow_partial=True``."""

    dir: str | None = None
    committed: int = 0
    total: int = 0


class _OneLine:
    """An OSError whose text is the engine's message (not ``[Errno …] …: filename``)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class DatasetExists(_OneLine, BeaverError, FileExistsError):
    """The folder holds a dataset already: pass ``resume=True`` to run its uncommitted
    blocks, or choose another ``out``. ``filename`` is the folder."""


class DatasetConflict(BeaverError, ValueError):
    """The folder holds another campaign's dataset or claim."""


class FormatError(BeaverError, ValueError):
    """A file's bytes (Parquet, JSON) cannot be decoded."""


class BeaverOSError(_OneLine, BeaverError, OSError):
    """Reading or writing failed (disk full, permission denied …): ``filename``, ``errno``."""
