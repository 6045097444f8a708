"""Writing user files so that they are never lost or half-written.

Everything the project writes that a user keeps (Q-tables, checkpoints,
figures, summaries, logs) goes through :func:`atomic_write`: the bytes go to
a temporary file in the same folder, are flushed to disk, and only then
replace the target by ``os.replace`` (atomic on POSIX). A failure at any
point (disk full, a crash, Ctrl-C) leaves the previous file as it was and
no temporary file behind.
"""

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_open(path, mode='w'):
    """Open a temporary file beside ``path``; on a clean exit it replaces ``path``."""
    if mode not in ('w', 'wb'):
        raise ValueError(f'atomic_open writes whole files: mode must be w or wb, not {mode!r}')
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    except OSError as exc:
        raise _naming(exc, path, None) from exc
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; a user's file gets the usual mode
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _naming(exc, path, tmp) from exc
        raise


def _naming(exc, path, tmp):
    """``exc`` naming ``path``: a write (disk full, file too large) fails with an OSError
    that names no file, or the temporary one; the user is told which of theirs it was
    (``[Errno 28] No space left on device: '<path>'``)."""
    if exc.errno is None or exc.filename not in (None, tmp):
        return exc
    return OSError(exc.errno, exc.strerror, str(path))


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path, data):
    """Write ``data`` (str or bytes) to ``path`` atomically."""
    with atomic_open(path, 'wb' if isinstance(data, (bytes, bytearray)) else 'w') as handle:
        handle.write(data)
    return Path(path)
