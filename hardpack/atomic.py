"""Atomic file replacement: a file at its final path is always complete.

Writers fill a temporary file in the destination folder, flush and fsync it,
then ``os.replace`` it over the destination (atomic on POSIX).  If anything
fails or the process is interrupted before the rename, the temporary file is
removed and any earlier file at the destination is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def check_writable(path, what: str = "output") -> Path:
    """Check, before any work, that :func:`atomic_path` will be able to write ``path``.

    The destination must not be a folder, its folder must exist and be a
    folder, and a file can be created in it (tried: a probe file is created
    and removed, which also holds for root, whom permission bits do not stop,
    and for read-only file systems).

    Parameters
    ----------
    path : str or os.PathLike
        The destination file.
    what : str
        The option or field named in the message (e.g. ``"--output"``).

    Returns
    -------
    Path

    Raises
    ------
    IsADirectoryError, NotADirectoryError, FileNotFoundError, PermissionError
        With a message naming ``what``, the path and the fix.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise IsADirectoryError(f"{what}: {str(path)!r} is a folder; give a file path (e.g. inside it)")
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(
            f"{what}: {str(path)!r} cannot be written: {str(folder)!r} is a file, not a folder; choose another path"
        )
    if not folder.is_dir():
        raise FileNotFoundError(f"{what}: folder {str(folder)!r} of {str(path)!r} does not exist; create it first")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise PermissionError(
            f"{what}: cannot write {str(path)!r}: folder {str(folder)!r} is not writable "
            f"({exc.strerror}); choose a writable folder"
        ) from None
    os.close(fd)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination.  Its folder must exist.
    suffix : str, optional
        Suffix of the temporary file (default: that of ``path``), useful for
        libraries that infer a format from it.

    Examples
    --------
    >>> with atomic_path("out.h5") as tmp:          # doctest: +SKIP
    ...     write_something(tmp)
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"output folder {str(folder)!r} does not exist; create it first")
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=(suffix if suffix is not None else path.suffix) + ".part", dir=folder
    )
    os.close(fd)
    # mkstemp creates the file with mode 0600; give the result the permissions an ordinary
    # open() would (0666 less the umask), so shared data and reports stay readable.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
