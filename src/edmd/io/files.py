"""Writing files so that a crash never leaves a half-written one.

:func:`atomic_file` writes into a temporary file beside the target, flushes it to disk and
renames it over the target; readers see either the old file or the new one, never a mix.
"""

from __future__ import annotations

import contextlib
import os
import tempfile


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_file(path, mode: str = "w", **open_kwargs):
    """Open a temporary file for writing; on a clean exit it replaces ``path`` atomically.

    ``mode`` is ``"w"`` (text, UTF-8 unless ``encoding=`` is given) or ``"wb"``. On an error
    the temporary file is removed and ``path`` is left as it was. The file gets the ordinary
    permissions (mkstemp would leave 0600).
    """
    path = os.fspath(path)
    if "b" not in mode:
        open_kwargs.setdefault("encoding", "utf-8")
    fd, tmp = tempfile.mkstemp(prefix=".edmd-", dir=os.path.dirname(os.path.abspath(path)))
    try:
        with os.fdopen(fd, mode, **open_kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_file(path, "w") as f:
        f.write(text)
