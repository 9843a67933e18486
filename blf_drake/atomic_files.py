"""Output files written whole or not at all.

Every file a command writes (reports, scenarios, run logs, figures,
recordings) goes through :func:`write_file` or :func:`replacing`: the data
goes to a temporary file in the destination's folder, is flushed and
fsync'ed, and then renamed onto the destination (``os.replace``, atomic on
one file system). A reader sees the old file or the new one, never a part;
on any failure (a full disk, an I/O error, Ctrl-C) the temporary is removed
and the destination is as it was, and an ``OSError`` comes out as
:class:`WriteError` naming the destination.

A destination that exists and is not a regular file (``/dev/null``,
``/dev/stdout``, a FIFO) cannot be replaced by a rename (that would put a
file where the device was): it is written directly, and a failure there
(``/dev/full``) is a :class:`WriteError` too. A symbolic link is followed:
the file it names is replaced, the link kept.

Plain standard library, below every layer of the package: any of them may
write through it.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

#: The most characters of the destination's name the temporary's name keeps
#: (a file name has at most 255 bytes).
_NAME_KEPT = 120


class WriteError(OSError):
    """An output that could not be written: ``filename`` is its destination,
    left as it was (``errno`` and ``strerror`` say why)."""


def write_file(path: str | Path, data: str | bytes) -> Path:
    """Writes ``data`` (text as UTF-8) to ``path`` whole or not at all (see
    the module); creates its folder; returns the path."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    with replacing(path) as stream:
        stream.write(data)
    return Path(path)


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[BinaryIO]:
    """A binary stream whose content replaces ``path`` when the block ends
    without an exception (for ``np.savez``, ``Figure.savefig``); on an
    exception the destination is left as it was and the exception goes on,
    an ``OSError`` as :class:`WriteError`."""
    path = Path(path)
    if path.exists() and not path.is_file():  # a device, a FIFO: no rename
        try:
            with open(path, "wb") as stream:
                yield stream
        except WriteError:
            raise
        except OSError as error:
            raise _write_error(error, path) from None
        return
    target = path.resolve()  # a link's file is replaced, not the link
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, temporary = _create_temporary(target)
    except OSError as error:
        raise _write_error(error, path) from None
    try:
        with os.fdopen(fd, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        with contextlib.suppress(FileNotFoundError):
            os.chmod(temporary, stat.S_IMODE(os.stat(target).st_mode))
        os.replace(temporary, target)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, OSError) and not isinstance(error, WriteError):
            raise _write_error(error, path) from None
        raise
    _sync_folder(target.parent)


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new file beside ``target``, open for writing, with the mode a new
    file gets (0o666 less the umask, as ``open`` would give ``target``)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    while True:
        temporary = target.with_name(
            f".{target.name[:_NAME_KEPT]}.{secrets.token_hex(4)}.tmp"
        )
        try:
            return os.open(temporary, flags, 0o666), temporary
        except FileExistsError:
            continue


def _sync_folder(folder: Path) -> None:
    """Makes the rename durable. The file is in place already: a folder that
    cannot be synced (some file systems refuse) is no failure of the write."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_error(error: OSError, path: Path) -> WriteError:
    return WriteError(error.errno, error.strerror or str(error), str(path))
