"""Reading an input file safely: a regular file of bounded size, never blocking.

Every file launchdiv reads from a user (a vehicle file, a trajectory, a motor's thrust curve)
goes through :func:`read_input_bytes`: a directory, a FIFO, a device or a file past the limit is
refused with one line naming the file before anything is parsed.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from launchdiv_ros.core.errors import InputError, printable

_FILE_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
               (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
               (stat.S_ISSOCK, "a socket"))
_OPEN_ERRORS = {errno.ELOOP: "a loop of symbolic links", errno.EACCES: "permission denied",
                errno.ENAMETOOLONG: "the file name is too long",
                errno.ENOTDIR: "a part of the path is not a directory",
                errno.ENXIO: "not a file that can be read (a socket?)"}


def _size_text(limit: int) -> str:
    if limit >= 2**20:
        return f"{limit / 2**20:g} MiB"
    return f"{limit / 2**10:g} kiB"


def read_input_bytes(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of the file ``path`` (a ``what``, e.g. "vehicle file", for the messages),
    refused (InputError naming the file) unless it is a regular file of at most ``limit``
    bytes. The file is opened without blocking (a FIFO with no writer would wait forever) and
    checked through its descriptor, so a path swapped after the check cannot slip a device in;
    at most the limit plus one byte is ever read (a /proc file reports size 0)."""
    shown = printable(str(path), 200) or "<empty file name>"
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise InputError(f"{shown}: no such {what}") from None
    except ValueError:  # an embedded NUL: no such file can exist
        raise InputError(f"{shown}: cannot be a file name (it holds a NUL character)") from None
    except OSError as err:
        reason = _OPEN_ERRORS.get(err.errno or 0, err.strerror or type(err).__name__)
        raise InputError(f"{shown}: cannot read the {what} ({reason})") from None
    rule = f"a {what} is at most {limit} bytes ({_size_text(limit)})"
    try:
        status = os.fstat(fd)
        if not stat.S_ISREG(status.st_mode):
            kind = next((k for test, k in _FILE_KINDS if test(status.st_mode)), "not a file")
            raise InputError(f"{shown}: is {kind}, not a regular {what}")
        if status.st_size > limit:
            raise InputError(f"{shown}: {status.st_size} bytes; {rule}")
        os.set_blocking(fd, True)
        chunks: list[bytes] = []
        size = 0
        while size <= limit:
            chunk = os.read(fd, limit + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as err:
        raise InputError(f"{shown}: cannot read the {what} "
                         f"({err.strerror or type(err).__name__})") from None
    finally:
        os.close(fd)
    if size > limit:
        raise InputError(f"{shown}: more than {limit} bytes; {rule}")
    return b"".join(chunks)


def read_input_text(path: str | Path, limit: int, what: str) -> str:
    """:func:`read_input_bytes` decoded as UTF-8 (InputError naming the first bad byte)."""
    data = read_input_bytes(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{printable(str(path), 200)}: not UTF-8 text (byte {err.start} is "
                         f"{data[err.start]:#04x}); a {what} is UTF-8 text") from None
