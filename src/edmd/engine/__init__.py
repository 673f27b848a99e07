"""The compiled core: small Numba kernels over flat arrays, no Python objects per event.

Where the compiled code is cached, and why it is never stale
------------------------------------------------------------
Numba's on-disk cache (``cache=True``) invalidates a function's cached machine code only when
the function's *own* source file changes; the engine's kernels inline helpers from the other
engine files, so an edit to, say, ``geometry.py`` alone would leave ``loop.run_loop`` running
the old code. Importing this package therefore hashes all engine sources (:data:`SOURCE_HASH`)
and registers :class:`~edmd.engine.jit.EngineCacheLocator` with Numba: every function defined
in this directory caches in ``<Numba's directory>/edmd-engine-<hash>/``, where Numba's
directory is the one it would pick anyway (``$NUMBA_CACHE_DIR/<its subdirectory for this
path>`` when ``NUMBA_CACHE_DIR`` is set, else ``__pycache__`` beside the sources, else the
user's cache directory when the install is read-only). So:

- an edit to any engine file changes the hash, finds an empty directory and compiles afresh;
- installs of different engine sources sharing one ``NUMBA_CACHE_DIR`` (a cluster) use
  different directories and never overwrite or delete each other's files; the same sources
  reuse one another's code as Numba allows;
- functions outside the engine (a user's own ``@njit(cache=True)``) cache exactly where they
  did: the locator declines them and Numba goes on to its own;
- if no location is writable at all, the engine compiles into a temporary directory of the
  process (correct, just not reused).

Each Numba directory keeps the :data:`~edmd.engine.jit.KEEP_VERSIONS` most recently used hash
directories of its one install path and drops older ones (nothing else is ever removed).
"""

import hashlib
import pathlib

from . import jit

_HERE = pathlib.Path(__file__).resolve().parent


def _source_hash(directory: pathlib.Path = _HERE) -> str:
    """SHA-256 over the names and bytes of every ``*.py`` file in ``directory`` (hex)."""
    h = hashlib.sha256()
    for p in sorted(directory.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


#: the hash of the engine sources this process runs; names its cache directory
SOURCE_HASH = _source_hash()

jit.install(str(_HERE), SOURCE_HASH)
