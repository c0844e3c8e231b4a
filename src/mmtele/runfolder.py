"""A run folder belongs to one run, and says so in its manifest.

``manifest.json`` lists the files the run wrote (name and size [bytes]), its status, the mmtele
version and the scenario's name and seed. It is written when the run claims the folder
(``"status": "incomplete"``) and again, atomically, as the last thing the run does
(``"complete"``); a run that fails or is cut short leaves ``"incomplete"`` with the files it
had written. So a folder always says whose it is and whether to trust it.

:func:`claim` refuses a folder that holds anything but a previous mmtele run, and a previous run
unless ``force``; with ``force`` it removes only the files that run's manifest lists. A user's
own files are never touched.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from mmtele import __version__
from mmtele.errors import RunFolderError

MANIFEST = "manifest.json"


def _read(folder: Path) -> dict[str, Any] | None:
    path = folder / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) and data.get("producer") == "mmtele" else None


def manifest(folder: Path) -> dict[str, Any] | None:
    """``folder``'s manifest (what it holds, whose it is), or None for a folder mmtele did not
    write (no manifest, or a damaged one)."""
    return _read(Path(folder))


def status(folder: Path) -> str | None:
    """The run's status in ``folder``'s manifest (``complete``, ``incomplete``), or None for a
    folder without an mmtele manifest."""
    data = _read(Path(folder))
    return None if data is None else str(data.get("status"))


class RunFolder:
    """A claimed run folder: :meth:`add` each file as it is written, :meth:`finish` last."""

    def __init__(self, path: Path, kind: str, scenario: str, seed: int | None) -> None:
        self.path = path
        self.info: dict[str, Any] = {"producer": "mmtele", "version": __version__, "kind": kind,
                                     "scenario": scenario, "seed": seed,
                                     "status": "incomplete", "files": {}}
        self.write()

    def add(self, *names: str) -> None:
        """Files (relative to the folder) the run has written or is writing. A folder name
        (ending in ``/``) is a bag the run writes: the run's files in it are its
        ``<name>_NNNNN.mcap`` and ``metadata.yaml``, listed one by one by :meth:`finish`."""
        files = self.info["files"]
        for name in names:
            target = self.path / name
            files[name] = target.stat().st_size if target.is_file() else None

    def write(self) -> None:
        text = json.dumps(self.info, indent=2) + "\n"
        tmp = self.path / f".{MANIFEST}.tmp"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, self.path / MANIFEST)

    def finish(self, status: str, **extra: Any) -> None:
        """The last write: every listed file's size now, and ``status``."""
        files = self.info["files"]
        for name in [n for n in files if n.endswith("/")]:
            d = self.path / name
            for f in sorted(d.glob(f"{d.name}_*.mcap")) + sorted(d.glob("metadata.yaml")):
                files[str(f.relative_to(self.path))] = f.stat().st_size
        for name in list(files):
            f = self.path / name
            if name.endswith("/"):
                continue
            if f.is_file():
                files[name] = f.stat().st_size
            else:
                del files[name]  # planned, never written (or removed: a summary's time series)
        self.info["status"] = status
        self.info.update(extra)
        self.write()


def claim(path: Path, kind: str, scenario: str, seed: int | None,
          force: bool = False, free: tuple[str, ...] = ()) -> RunFolder:
    """Claim ``path`` for a new run (creating it): refused if it holds files that are no mmtele
    run's, or a previous run without ``force`` (:class:`~mmtele.errors.RunFolderError`). Each
    name in ``free`` (a folder the run will create, such as its bag) must be absent once the
    previous run's files are gone; every refusal comes before anything is deleted."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunFolderError(f"{str(path)!r} is a file, not a folder")
    if path.is_dir():
        entries = sorted(p.name for p in path.iterdir())
        if entries:
            prev = _read(path)
            if prev is None:
                shown = ", ".join(entries[:4]) + (", ..." if len(entries) > 4 else "")
                raise RunFolderError(f"{str(path)!r} holds files that are not an mmtele run's "
                                     f"({shown}); give --out a new or empty folder")
            if not force:
                raise RunFolderError(
                    f"{str(path)!r} holds a previous run ({prev.get('kind', 'run')} of "
                    f"{prev.get('scenario')!r}, seed {prev.get('seed')}, "
                    f"{prev.get('status')}); pass --force to replace it, or give --out "
                    "another folder")
            for name in free:
                _check_free(path, name, prev)
            _remove(path, prev)
    try:
        path.mkdir(parents=True, exist_ok=True)
        return RunFolder(path, kind, scenario, seed)
    except OSError as exc:
        raise RunFolderError(f"cannot create run folder {str(path)!r}: {exc.strerror}") from None


def _own_bag_entry(entry: Path, bag: str) -> bool:
    """Whether ``entry`` in a bag folder named ``bag`` is one a run's bag writer makes."""
    return (entry.name in ("metadata.yaml", "metadata.yaml.tmp")
            or (entry.name.startswith(f"{bag}_") and entry.name.endswith(".mcap"))
            or entry.name.startswith(".segment-"))


def _check_free(path: Path, name: str, prev: dict[str, Any]) -> None:
    """Refuse if ``path/name`` would still exist after the previous run's files are removed."""
    target = path / name
    if not target.exists() and not target.is_symlink():
        return
    listed = prev.get("files")
    if isinstance(listed, dict) and f"{name}/" in listed and target.is_dir() \
            and not target.is_symlink():
        left = sorted(e.name for e in target.iterdir() if not _own_bag_entry(e, name))
        if not left:
            return
        shown = ", ".join(left[:4]) + (", ..." if len(left) > 4 else "")
        raise RunFolderError(f"{str(target)!r} holds files that are not the previous run's "
                             f"({shown}); nothing was deleted: move them, or give --out another "
                             "folder")
    raise RunFolderError(f"{str(target)!r} exists and is not the previous run's; nothing was "
                         "deleted: move it, or give --out another folder")


def _remove(path: Path, prev: dict[str, Any]) -> None:
    """Remove the files a previous run's manifest lists (and the folders they leave empty)."""
    root = path.resolve()
    listed = prev.get("files")
    files: dict[str, Any] = listed if isinstance(listed, dict) else {}
    dirs: set[Path] = set()
    for name in files:
        f = (path / str(name)).resolve()
        if root not in f.parents:  # a manifest names only files inside its folder
            continue
        if str(name).endswith("/") and f.is_dir():  # a bag the run was writing: its own files
            for g in f.iterdir():
                if _own_bag_entry(g, f.name) and (g.is_file() or g.is_symlink()):
                    g.unlink()
            dirs.add(f)
            continue
        if f.is_file() or f.is_symlink():
            f.unlink()
        if f.parent != root:
            dirs.add(f.parent)
    for d in sorted(dirs, key=lambda p: len(p.parts), reverse=True):
        for tmp in d.glob(".segment-*"):  # a bag's private folder a kill left behind
            shutil.rmtree(tmp, ignore_errors=True)
        try:
            d.rmdir()
        except OSError:
            pass  # not empty: what is left is not the run's
    (path / MANIFEST).unlink(missing_ok=True)
    for tmp in path.glob(".*.tmp"):
        if tmp.name.removeprefix(".").removesuffix(".tmp") in files:
            tmp.unlink()
