"""The web process's cheap look at an upload: its format tag, demonstration id and task, and the
counts it declares, without decoding or validating its arrays.

An upload is decoded and validated once, in a parser process of the worker pool
(:func:`ingest.prepare.prepare_bytes`); the web process only needs to know which demonstration it
is (for the job row and the 202) and to refuse at once what is plainly not one. So a 485 KiB
``.npz`` of 200,000 zero frames or a 9 MB JSON costs the web process milliseconds, not seconds
and gigabytes:

- JSON: msgspec (compiled) reads the top level into a struct of the few header fields, every
  other value skipped unparsed; nesting deeper than the decoder's recursion bound is refused
  (the exact depth cap is checked by the parser process);
- ``.npz``: the zip directory (the inflated size), the small ``header`` member, and the shape of
  ``time`` from the first bytes of its member (the frame count), nothing else inflated;
- an importer upload (``*.import.zip``, :mod:`ingest.parser.importers.import_bundle`): its mapping
  file, parsed and validated (demo id and task come from it); the recording is left to the worker.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from dataclasses import dataclass
from typing import Any

import msgspec

from ingest.formats import DEFAULT_MAX_BYTES, FormatError
from ingest.input_limits import InputLimits, json_depth
from ontology.ids import RULE, is_id

__all__ = ["UploadHeader", "read_header"]

IMPORT_SUFFIX = ".import.zip"  # ingest.parser.importers.import_bundle.SUFFIX (imported only when one comes)

_FORMATS = ("tracks/1", "segments/1")
_DEPTH_PREFIX = 64 * 1024
_HEADER_MEMBER_MAX = 4 * 2**20  # an .npz's header JSON (names, agents, objects): kilobytes in practice


@dataclass(frozen=True)
class UploadHeader:
    """What the web process knows of an upload before the parser process has read it.

    Attributes
    ----------
    format : str
        ``"tracks/1"`` or ``"segments/1"``.
    demo_id, task : str
        The demonstration and its task (checked against the one id rule).
    """

    format: str
    demo_id: str
    task: str


class _Header(msgspec.Struct):
    format: Any = None
    demo_id: Any = None
    task: Any = None
    hands: dict[str, msgspec.Raw] | None = None  # counted; each entry stays raw bytes
    objects: dict[str, msgspec.Raw] | None = None


class _Plain(msgspec.Struct):  # hands or objects not maps: the parser process says what is wrong
    format: Any = None
    demo_id: Any = None
    task: Any = None


_HEADER = msgspec.json.Decoder(_Header)
_PLAIN = msgspec.json.Decoder(_Plain)


def read_header(data: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES,
                caps: InputLimits | None = None) -> UploadHeader:
    """The header of an upload: empty, too large, not JSON or not a zip, an unknown format tag, a
    bad or missing id, or more hands, objects or frames than ``caps`` allow is a FormatError.

    Parameters
    ----------
    data : bytes
        The upload (JSON, or an ``.npz`` by name or by its zip magic).
    filename : str, optional
        Its name; ``.npz`` selects the npz reader.
    max_bytes : int, optional
        Largest upload accepted.
    caps : InputLimits, optional
        What one upload may hold.

    Returns
    -------
    UploadHeader
        Format, demo id and task.

    Raises
    ------
    ingest.formats.FormatError
        Plainly not a valid upload (where and reason named, as the full validation would).

    Notes
    -----
    JSON: one compiled pass over the bytes that builds only the header's few values. ``.npz``: the
    zip directory, one small member and ~128 bytes of another. Neither builds an array.

    Examples
    --------
    >>> read_header(b'{"format": "segments/1", "demo_id": "d1", "task": "ikea_lack", "segments": [1, 2]}')
    UploadHeader(format='segments/1', demo_id='d1', task='ikea_lack')
    >>> read_header(b'{"format": "segments/1", "demo_id": "..", "task": "t"}')
    Traceback (most recent call last):
    ...
    ingest.format_error.FormatError: demo_id: '..' is not a valid name: 1-80 characters of letters, digits, '_', ':', '-' and '.', starting with a letter or digit, no '..' and no trailing '.'
    """
    caps = caps or InputLimits()
    if len(data) == 0:
        raise FormatError("", "empty demonstration: the upload has no content")
    if len(data) > max_bytes:
        raise FormatError("", f"demonstration is {len(data)} bytes; the limit is {max_bytes}")
    if filename.endswith(IMPORT_SUFFIX):  # a recording in an importer's format with its mapping
        from ingest.parser.importers.import_bundle import header

        m = header(data, caps.inflated).mapping
        return UploadHeader("tracks/1", _check_name(m.demo_id, "demo_id"), _check_name(m.task, "task"))
    if filename.endswith(".npz") or data[:4] == b"PK\x03\x04":
        return _npz_header(data, caps)
    return _json_header(data, caps)


def _json_header(data: bytes, caps: InputLimits) -> UploadHeader:
    try:
        try:
            top: _Header | _Plain = _HEADER.decode(data)
        except msgspec.ValidationError:  # not an object, or hands/objects not maps
            top = _PLAIN.decode(data)
    except RecursionError:
        raise FormatError("", f"JSON nested too deep; a demonstration needs at most {caps.depth} levels") from None
    except (msgspec.ValidationError, msgspec.DecodeError) as exc:
        # say "nested" when the start of it is (a cheap look: the first 64 KiB)
        if (depth := json_depth(data[:_DEPTH_PREFIX])) > caps.depth:
            raise FormatError("", f"JSON nested {depth}+ levels deep; a demonstration needs at most {caps.depth}") from None
        if isinstance(exc, msgspec.ValidationError):  # valid JSON, but not an object
            raise FormatError("", f"a demonstration is a JSON object ({exc})") from None
        if (constant := _constant_at(data, str(exc))) is not None:  # the message the full decoder gives
            raise FormatError("", f"{constant} is not a number JSON allows; use null where the tracker lost a hand") from None
        raise FormatError("", f"malformed JSON: {exc}") from None
    fmt, demo_id, task = top.format, top.demo_id, top.task
    _check_format(fmt)
    for group, cap in (("hands", caps.hands), ("objects", caps.objects)):
        entries = getattr(top, group, None)
        if isinstance(entries, dict) and len(entries) > cap:
            raise FormatError(group, f"{len(entries)} {group}; one upload may hold at most {cap}: split the recording")
    return UploadHeader(fmt, _check_name(demo_id, "demo_id"), _check_name(task, "task"))


def _constant_at(data: bytes, message: str) -> str | None:
    """``NaN`` / ``Infinity`` / ``-Infinity`` where msgspec stopped (``... (byte N)``), else None."""
    found = re.search(r"\(byte (\d+)\)", message)
    if found is None:
        return None
    at = data[int(found.group(1)):int(found.group(1)) + 9]
    return next((c for c in ("NaN", "Infinity", "-Infinity") if at.startswith(c.encode())), None)


def _npz_header(data: bytes, caps: InputLimits) -> UploadHeader:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            infos = {i.filename: i for i in z.infolist()}
            inflated = sum(i.file_size for i in infos.values())
            if inflated > caps.inflated:
                raise FormatError("", f"the .npz inflates to {inflated} bytes; one upload may inflate to at most "
                                      f"{caps.inflated}")
            member = infos.get("header.npy")
            if member is None:
                raise FormatError("header", "missing from the npz (an .npz upload is tracks/1: see ingest.formats.to_npz)")
            if member.file_size > _HEADER_MEMBER_MAX:
                raise FormatError("header", f"the npz header is {member.file_size} bytes; at most {_HEADER_MEMBER_MAX}")
            import numpy as np

            with z.open(member) as f:
                text = str(np.lib.format.read_array(f, allow_pickle=False))
            frames = _frames(z, infos.get("time.npy"))
    except FormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - any decoding failure is a bad upload
        raise FormatError("", f"unreadable .npz: {exc}") from None
    try:
        head = json.loads(text)
    except ValueError as exc:
        raise FormatError("header", f"the npz header is not JSON: {exc}") from None
    if not isinstance(head, dict):
        raise FormatError("header", "the npz header must be a JSON object")
    fmt = head.get("format")
    _check_format(fmt)
    if fmt != "tracks/1":
        raise FormatError("format", "an .npz upload must be tracks/1")
    if frames is not None and frames > caps.frames:
        raise FormatError("time", f"{frames} frames; one upload may hold at most {caps.frames}: split the recording")
    for group, cap in (("hands", caps.hands), ("objects", caps.objects)):
        entries = head.get(group)
        if isinstance(entries, dict) and len(entries) > cap:
            raise FormatError(group, f"{len(entries)} {group}; one upload may hold at most {cap}: split the recording")
    return UploadHeader(fmt, _check_name(head.get("demo_id"), "demo_id"), _check_name(head.get("task"), "task"))


def _frames(z: zipfile.ZipFile, member: zipfile.ZipInfo | None) -> int | None:
    """The length of the ``time`` array from its .npy header (the first bytes of the member only)."""
    if member is None:
        return None
    import numpy as np

    with z.open(member) as f:
        version = np.lib.format.read_magic(f)
        shape, _, _ = (np.lib.format.read_array_header_1_0(f) if version == (1, 0)
                       else np.lib.format.read_array_header_2_0(f))
    return int(shape[0]) if shape else 1


def _check_format(fmt: Any) -> None:
    if fmt is None:
        raise FormatError("format", "missing; expected 'tracks/1' or 'segments/1'")
    if fmt not in _FORMATS:
        raise FormatError("format", f"unknown format tag {fmt!r}; expected 'tracks/1' or 'segments/1'")


def _check_name(value: Any, field: str) -> str:
    if value is None:
        raise FormatError(field, "Field required")
    if not isinstance(value, str):
        raise FormatError(field, "Input should be a valid string")
    if not is_id(value):
        raise FormatError(field, f"{value[:100]!r} is not a valid name: {RULE}")
    return value
