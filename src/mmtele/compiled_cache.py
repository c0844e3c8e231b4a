"""Where numba keeps mmtele's compiled code: a folder per version of the package's source.

numba's cache (``cache=True``) checks a compiled function against the modification time and size
of the file that defines it, and of nothing else. A compiled step that calls a function of
another file therefore keeps its old machine code when only the callee changes: a researcher who
edits ``estimation/flexible_robust.py`` and runs again gets the old estimator from the compiled
loop, silently. (Seen here: a new column stayed NaN and a new bound was not applied until the
cache was cleared.)

So the cache folder is keyed by a hash of every ``.py`` file of the package:
``NUMBA_CACHE_DIR`` is set to ``<base>/numba-<hash>`` before numba is imported, where ``<base>``
is ``$NUMBA_CACHE_DIR`` if the user set one, else ``$XDG_CACHE_HOME/mmtele`` (``~/.cache/mmtele``).
Any change to the source starts a fresh folder, which compiles once (about a minute for the
simulation's loop on a quiet 2-core machine) and is then reused. Folders not used for
:data:`KEEP_DAYS` days are removed. Hashing the source takes a few milliseconds per process.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

KEEP_DAYS = 14.0
"""A cache folder of another source version unused this long [days] is removed."""
_PREFIX = "numba-"


def source_hash(package: Path | None = None) -> str:
    """A hash of the package's Python source: every ``.py`` file's path and bytes."""
    root = package if package is not None else Path(__file__).resolve().parent
    h = hashlib.blake2b(digest_size=10)
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _base() -> Path:
    user = os.environ.get("MMTELE_NUMBA_BASE") or os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "mmtele"


def _prune(base: Path, keep: Path) -> None:
    cutoff = time.time() - KEEP_DAYS * 86400.0
    try:
        for d in base.glob(_PREFIX + "*"):
            if d != keep and d.is_dir() and d.stat().st_mtime < cutoff:
                shutil.rmtree(d, ignore_errors=True)
    except OSError:
        pass  # another process pruning, or a folder we may not touch: leave it


def use_source_keyed_cache() -> Path:
    """Point numba's cache at this source version's folder (created if missing); returns it."""
    base = _base()
    os.environ.setdefault("MMTELE_NUMBA_BASE", str(base))  # child processes keep the same base
    folder = base / (_PREFIX + source_hash())
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # in use: not pruned
    except OSError:  # a read-only home: a private folder for this machine's user
        folder = Path(tempfile.gettempdir()) / f"mmtele-{os.getuid()}" / folder.name
        folder.mkdir(parents=True, exist_ok=True)
    else:
        _prune(base, folder)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # imported before mmtele: make it read the folder again
        from numba.core import config

        config.reload_config()
    return folder


__all__ = ["KEEP_DAYS", "source_hash", "use_source_keyed_cache"]
