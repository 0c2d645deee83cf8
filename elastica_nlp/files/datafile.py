"""Reading files as untrusted data: strict JSON, JSON Lines and TOML, bounded in size and depth.

Everything the library reads from disk (checkpoints, the ``reproduce`` journal, sweep files,
channel TOML files, run configurations, sweep case files, calibration CSV files) comes from a
results folder or a colleague's e-mail and is treated as data, never as code: nothing is
unpickled or evaluated. The readers here are the common first layer of every such file:

- the file is read only if it is a regular file of at most ``max_bytes`` (a directory, a FIFO,
  a file that cannot be read or is too large is a :class:`DataFileError` before any parsing);
- JSON is parsed strictly: no ``NaN``/``Infinity``, no duplicate keys in an object, integers of
  at most :data:`MAX_INT_DIGITS` digits, nesting at most :data:`MAX_DEPTH` deep;
- JSON Lines keeps the complete lines (a last line without its newline was cut off by a stop and
  is returned apart, so that a writer can truncate it before appending);
- TOML is parsed by ``tomllib`` with the same limits on integers and depth;
- :func:`parse_decimal` reads one number written as a plain ASCII decimal (``1.5``, ``-2e-3``),
  refusing what Python's ``float()`` would also take (``1_2``, Arabic-Indic digits, ``nan``);
- :func:`with_checksum` and :func:`check_checksum` seal a record (one JSON object of a JSON Lines
  file) with the SHA-256 of its canonical JSON, so that accidental damage to a line that still
  parses (a flipped digit, a line edited by hand) is found on read.

Every error is one line that names the file and what is wrong; the readers change nothing on
disk. The checks of each format's content (types, ranges, version) are done by its own module
on the structures returned here.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import stat
from pathlib import Path

__all__ = [
    "DataFileError",
    "MAX_DEPTH",
    "MAX_INT_DIGITS",
    "read_data",
    "parse_json",
    "read_json",
    "read_jsonl",
    "read_text",
    "read_jsonl_lines",
    "read_toml",
    "parse_decimal",
    "check_depth",
    "canonical_json",
    "with_checksum",
    "check_checksum",
    "key_difference",
]

#: deepest nesting of arrays and objects (tables) accepted in any data file
MAX_DEPTH = 32
#: longest integer literal accepted (a count or an index never needs more)
MAX_INT_DIGITS = 20
#: default size limit of a data file [bytes]
DEFAULT_MAX_BYTES = 64 * 2**20


class DataFileError(ValueError):
    """A data file that cannot be used: the message names the file and what is wrong (one line)."""


def _where(path: str | os.PathLike) -> str:
    return repr(os.fspath(path))


def read_data(path: str | os.PathLike, what: str, *, max_bytes: int = DEFAULT_MAX_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (``what`` names it in messages: "checkpoint")."""
    where = f"{what} {_where(path)}"
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise DataFileError(f"{where} does not exist") from None
    except IsADirectoryError:
        raise DataFileError(f"{where} is a folder, not a file") from None
    except OSError as exc:
        raise DataFileError(f"{where} cannot be read: {exc.strerror or exc}") from None
    except ValueError:  # a NUL character in the path: no file can have that name
        raise DataFileError(f"{where} cannot be read: its name holds a NUL character") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise DataFileError(f"{where} is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise DataFileError(f"{where} is not a regular file")
        if st.st_size > max_bytes:
            raise DataFileError(f"{where} is {st.st_size} bytes, more than the {max_bytes} a {what} may have")
        chunks = []
        size = 0
        while True:
            try:
                chunk = os.read(fd, 1 << 20)
            except OSError as exc:
                raise DataFileError(f"{where} cannot be read: {exc.strerror or exc}") from None
            if not chunk:
                break
            size += len(chunk)
            if size > max_bytes:  # grew while being read
                raise DataFileError(f"{where} is more than the {max_bytes} bytes a {what} may have")
            chunks.append(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]{1,40}\Z")


def _shown_key(key: str) -> str:
    """A key as a message quotes it: its repr, cut after 40 characters."""
    return repr(key) if len(key) <= 40 else repr(key[:37]) + "..."


def _path(link: tuple | None) -> str:
    """``points[3][1]`` or ``arc.radius`` from the chain (parent, key) built by :func:`check_depth`
    (a key other than a short word of letters, digits, ``_`` and ``-`` is quoted, so that the
    message stays one line)."""
    keys = []
    while link is not None:
        link, key = link
        keys.append(key)
    text = ""
    for key in reversed(keys):
        if isinstance(key, int):
            text += f"[{key}]"
        elif _BARE_KEY.match(key):
            text += f".{key}" if text else key
        else:
            text += f"[{_shown_key(key)}]"
    return text if len(text) <= 200 else text[:197] + "..."


def check_depth(obj: object, where: str, limit: int = MAX_DEPTH) -> None:
    """Refuse a structure nested more than ``limit`` deep, or holding a non-finite float or an
    integer of more than :data:`MAX_INT_DIGITS` digits (iteratively: no recursion limit is hit).
    The message names the key of the offending value (``points[3][1]``)."""
    stack: list[tuple[object, int, tuple | None]] = [(obj, 1, None)]
    while stack:
        value, depth, link = stack.pop()
        items = value.items() if isinstance(value, dict) else enumerate(value)  # type: ignore[arg-type]
        if depth > limit:
            raise DataFileError(f"{where}: nested more than {limit} levels deep")
        for k, v in items:
            if isinstance(v, (dict, list)):
                stack.append((v, depth + 1, (link, k)))
            elif isinstance(v, float):
                if not math.isfinite(v):
                    raise DataFileError(
                        f"{where}: a number out of range (it overflows to infinity) at {_path((link, k))}"
                    )
            elif isinstance(v, _Refused):
                raise DataFileError(f"{where}: {v.problem} at {_path((link, k))}")
            elif (
                isinstance(v, int)
                and not isinstance(v, bool)
                and v.bit_length() > 60
                and len(str(abs(v))) > MAX_INT_DIGITS
            ):
                raise DataFileError(
                    f"{where}: an integer of more than {MAX_INT_DIGITS} digits at {_path((link, k))}"
                )


def _no_duplicates(where: str):
    def hook(pairs: list[tuple[str, object]]) -> dict:
        out: dict = {}
        for k, v in pairs:
            if k in out:
                raise DataFileError(f"{where}: the key {_shown_key(k)} appears twice in one object")
            out[k] = v
        return out

    return hook


class _Refused:
    """A JSON value the strict reader refuses (NaN, an over-long integer), left in its place while
    the text is parsed so that :func:`check_depth` can name its key in the message."""

    __slots__ = ("problem",)

    def __init__(self, problem: str) -> None:
        self.problem = problem


def _constant(name: str) -> _Refused:
    return _Refused(f"{name} is not a number JSON allows (write a finite number)")


def _integer(text: str) -> int | _Refused:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        return _Refused(f"an integer of {digits} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def parse_json(text: str | bytes, where: str) -> object:
    """One JSON value, strictly (see the module's docstring); ``where`` prefixes every message."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise DataFileError(
                f"{where}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at {exc.start})"
            ) from None
    try:
        value = json.loads(
            text,
            object_pairs_hook=_no_duplicates(where),
            parse_constant=_constant,
            parse_int=_integer,
        )
    except json.JSONDecodeError as exc:
        raise DataFileError(
            f"{where}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})"
        ) from None
    except RecursionError:
        raise DataFileError(f"{where}: nested more than {MAX_DEPTH} levels deep") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise DataFileError(f"{where}: a number out of range (it overflows to infinity)")
    if isinstance(value, _Refused):
        raise DataFileError(f"{where}: {value.problem}")
    if isinstance(value, (dict, list)):
        check_depth(value, where)
    return value


def read_json(path: str | os.PathLike, what: str, *, max_bytes: int = DEFAULT_MAX_BYTES) -> object:
    """The JSON value in the file ``path`` (strict; one-line :class:`DataFileError` otherwise)."""
    return parse_json(read_data(path, what, max_bytes=max_bytes), f"{what} {_where(path)}")


def read_jsonl(
    path: str | os.PathLike, what: str, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> tuple[list[object], int, bool]:
    """The complete lines of a JSON Lines file: (values, bytes they take, whether a torn last line
    (no newline: cut off by a stop) follows them). A bad complete line is an error naming it."""
    values, _, end, torn = read_jsonl_lines(path, what, max_bytes=max_bytes)
    return values, end, torn


def read_jsonl_lines(
    path: str | os.PathLike, what: str, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> tuple[list[object], list[int], int, bool]:
    """As :func:`read_jsonl`, with the byte offset at which each complete line starts (a writer
    that continues the file after its ``k``-th line truncates it at ``offsets[k]``):
    (values, offsets, bytes the complete lines take, whether a torn last line follows)."""
    data = read_data(path, what, max_bytes=max_bytes)
    end = data.rfind(b"\n") + 1
    values, offsets = [], []
    pos = 0
    for i, line in enumerate(data[:end].split(b"\n")[:-1], start=1):
        offsets.append(pos)
        pos += len(line) + 1
        values.append(parse_json(line, f"{what} {_where(path)}, line {i}"))
    return values, offsets, end, end < len(data)


def key_difference(got: object, want: object) -> str:
    """'unexpected a, b; no c': how the keys ``got`` differ from the keys ``want`` (for messages)."""
    extra, missing = sorted(set(got) - set(want)), sorted(set(want) - set(got))  # type: ignore[call-overload]

    def name(k: object) -> str:  # a key read from a file may hold anything: quote the odd ones
        return k if isinstance(k, str) and k.isidentifier() else json.dumps(k)[:40]

    parts = ([f"unexpected {', '.join(map(name, extra))}"] if extra else []) + (
        [f"no {', '.join(map(name, missing))}"] if missing else []
    )
    return "; ".join(parts)


#: the key of a record's checksum (:func:`with_checksum`)
CHECKSUM_KEY = "checksum"


def canonical_json(obj: object) -> str:
    """The canonical text of a JSON value: keys sorted, no blanks, ASCII, floats as ``repr`` (which
    reads back exactly), so that equal values have equal text whoever wrote them."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _digest(record: dict) -> str:
    body = {k: v for k, v in record.items() if k != CHECKSUM_KEY}
    return "sha256:" + hashlib.sha256(canonical_json(body).encode("ascii")).hexdigest()


def with_checksum(record: dict) -> dict:
    """``record`` with the field ``"checksum": "sha256:<hex>"``, the SHA-256 of its canonical JSON
    (:func:`canonical_json`) without that field."""
    return {**{k: v for k, v in record.items() if k != CHECKSUM_KEY}, CHECKSUM_KEY: _digest(record)}


def check_checksum(record: object, where: str) -> dict:
    """``record`` (a JSON object read from a file) without its checksum, if the checksum is there
    and right; else a one-line :class:`DataFileError` starting with ``where`` (the file and line).

    The checksum finds accidental damage (a changed digit, a line edited by hand); someone who
    edits a line and computes the checksum again is not stopped by it: the reader of each format
    also checks that the records agree with each other and with what they are derived from.
    """
    if not isinstance(record, dict):
        raise DataFileError(f"{where}: not a JSON object but {type(record).__name__}")
    saved = record.get(CHECKSUM_KEY)
    if saved is None:
        raise DataFileError(f"{where}: the record has no {CHECKSUM_KEY!r}")
    if not isinstance(saved, str) or saved != _digest(record):
        raise DataFileError(
            f"{where}: the checksum does not match the record (the line was changed after it was written)"
        )
    return {k: v for k, v in record.items() if k != CHECKSUM_KEY}


def read_text(
    path: str | os.PathLike, what: str, *, max_bytes: int = DEFAULT_MAX_BYTES, bom: bool = False
) -> str:
    """The UTF-8 text of the file ``path`` (``bom``: a leading byte-order mark, as spreadsheets
    write it, is dropped); a file that is not UTF-8 is a :class:`DataFileError` naming the byte."""
    data = read_data(path, what, max_bytes=max_bytes)
    try:
        return data.decode("utf-8-sig" if bom else "utf-8")
    except UnicodeDecodeError as exc:
        raise DataFileError(
            f"{what} {_where(path)}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at {exc.start})"
        ) from None


def read_toml(path: str | os.PathLike, what: str, *, max_bytes: int = 4 * 2**20) -> dict:
    """The table in a TOML file (integers and nesting bounded as for JSON)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    where = f"{what} {_where(path)}"
    text = read_text(path, what, max_bytes=max_bytes)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f"{where}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:
        raise DataFileError(f"{where}: nested more than {MAX_DEPTH} levels deep") from None
    except ValueError:
        # the one ValueError tomllib does not wrap: Python's limit on the digits of a decimal
        # integer (sys.get_int_max_str_digits(), 4300 by default)
        raise DataFileError(f"{where}: an integer of more than {MAX_INT_DIGITS} digits") from None
    check_depth(table, where)
    return table


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")


def parse_decimal(text: str) -> float | None:
    """``text`` (stripped of blanks) as a finite float if it is a plain ASCII decimal number, else None.

    ``float()`` also reads ``1_2``, ``nan``, ``inf`` and digits of other scripts; a data file
    holding those is more likely damaged than meant, so they are not numbers here. A decimal
    that overflows (``1e999``) is not a number either.
    """
    s = text.strip()
    if len(s) > 64 or not _DECIMAL.match(s):
        return None
    v = float(s)
    return v if math.isfinite(v) else None


def display(path: str | os.PathLike) -> str:
    """A path as messages show it (quoted)."""
    return _where(Path(path))
