"""Output files written whole or not at all, and output paths checked before a job starts.

:func:`write_atomic` writes to a temporary file in the target's folder and renames it onto
the target, so a crash never leaves half a file; the file gets the permissions the user's
umask gives a new file (0644 under umask 022), as if it had been opened directly.
:func:`check_writable` finds an output folder or file that cannot be written without
creating anything; :func:`ensure_folder` creates one. Failures are
:class:`~footforce.errors.ReportError`. Used by the reports (:mod:`footforce.benchmarks.reports`)
and the closed loop's results and animations (:mod:`footforce.control`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from footforce.errors import ReportError


def ensure_folder(folder: str | Path) -> Path:
    """Create ``folder`` (and parents) and check it is writable, else :class:`ReportError`."""
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"cannot create output folder {str(path)!r}: {exc.strerror}") from exc
    if not os.access(path, os.W_OK):
        raise ReportError(f"output folder {str(path)!r} is not writable")
    return path


def check_writable(path: str | Path, *, folder: bool = True) -> Path:
    """Raise :class:`ReportError` unless ``path`` -- an output folder (``folder``) or an
    output file -- can be written: it is (or would be created inside) a writable folder,
    and is not a file where a folder is wanted or a folder where a file is. Creates
    nothing, so a job can check every output before it starts."""
    path = Path(path)
    what = "output folder" if folder else "output file"
    if path.exists() and path.is_dir() != folder:
        raise ReportError(f"{what} {str(path)!r} is {'a file' if folder else 'a folder'}")
    if path.exists() and not os.access(path, os.W_OK):
        raise ReportError(f"{what} {str(path)!r} is not writable")
    parent = path if path.exists() and folder else path.parent
    while not parent.exists():  # the nearest folder that exists must let us create the rest
        parent = parent.parent
    if not parent.is_dir():
        raise ReportError(f"cannot create {what} {str(path)!r}: {str(parent)!r} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ReportError(f"cannot create {what} {str(path)!r}: {str(parent)!r} is not writable")
    return path


def _new_file_mode() -> int:
    """The permissions ``open()`` gives a new file under the process's umask (read by
    setting it and putting it back: there is no other portable way)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic(path: str | Path, write) -> Path:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``; the file gets
    the umask's permissions (``mkstemp`` makes it 0600). The temporary file keeps the
    final suffix, for writers that pick the format by it (Pillow)."""
    path = Path(path)
    ensure_folder(path.parent)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _new_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
