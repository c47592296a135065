"""The error of bad input: where in the document (a JSON path) and what is wrong.

Its own module, importing nothing, so that every reader of an upload (the pydantic models of
:mod:`ingest.formats`, the msgspec path of :mod:`ingest.track_arrays`, the rule tables, the
importers) raises the same exception without importing the others.
"""

from __future__ import annotations

__all__ = ["FormatError"]


class FormatError(ValueError):
    """Bad input: ``where`` is a JSON path into the document, ``reason`` says what is wrong.

    Parameters
    ----------
    where : str
        JSON path of the offending value (``hands.h1.positions[12]``); empty for the whole document.
    reason : str
        What is wrong, for a person to read.

    Examples
    --------
    >>> err = FormatError("time[3]", "times must be strictly increasing")
    >>> str(err), err.as_dict()["where"]
    ('time[3]: times must be strictly increasing', 'time[3]')
    """

    def __init__(self, where: str, reason: str):
        self.where = where
        self.reason = reason
        super().__init__(f"{where}: {reason}" if where else reason)

    def __reduce__(self) -> tuple[type[FormatError], tuple[str, str]]:
        # raised in a parser process, it crosses back to the writer with where and reason intact
        return (type(self), (self.where, self.reason))

    def as_dict(self) -> dict[str, str]:
        """``{"where", "reason"}``: the error body of a 4xx answer."""
        return {"where": self.where, "reason": self.reason}
