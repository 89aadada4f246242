"""Every file ujtool writes goes through here: atomic replacement and output checks.

A write goes to a temporary file in the destination's folder, is flushed and fsynced, and
then replaces the destination with ``os.replace`` (atomic on POSIX): a reader sees the old
file or the new one, never half of one, whatever stops the process (a full disk, a signal,
a crash). Checks of where a command will write run before the command's work starts, so
a bad path costs nothing and leaves nothing.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ..errors import OutputError

# Formats a picture can be written in, by the path's suffix (matplotlib's writers).
PICTURE_SUFFIXES = (".png", ".pdf", ".svg")

__all__ = ["PICTURE_SUFFIXES", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "check_output_dir", "check_output_file", "describe_os_error", "fsync_dir",
           "output_folder"]


def describe_os_error(exc: OSError) -> str:
    """A short reason for an OSError ('no space left on device', 'permission denied')."""
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    return (exc.strerror or type(exc).__name__).lower()


def fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (best effort where directories cannot be opened)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix, so writers that look at it pick
    the format); on success it is fsynced and replaces ``path``, on any failure it is
    removed and ``path`` is left as it was. OSErrors become one-line ``OutputError``s."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=
                                        f".tmp{path.suffix}")
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write here ({describe_os_error(exc)})") from exc
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _default_mode())
        os.replace(tmp, path)
        fsync_dir(folder)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: could not be written ({describe_os_error(exc)}); "
                          "nothing was changed there") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def output_folder(path: Path | str) -> Iterator[Path]:
    """Yield a temporary folder beside ``path`` to write a set of files into; on success
    the set appears at ``path`` at once (a rename when ``path`` does not exist yet, else
    file by file, each atomically), on any failure or interruption the temporary folder is
    removed and ``path`` is as it was."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.", suffix=".tmp"))
    except OSError as exc:
        raise OutputError(f"{path}: cannot write here ({describe_os_error(exc)})") from exc
    try:
        yield tmp
        for f in tmp.rglob("*"):
            if f.is_file():
                with open(f, "rb+") as handle:
                    os.fsync(handle.fileno())
        os.chmod(tmp, 0o777 & ~_umask())
        if not path.exists():
            os.replace(tmp, path)
        else:
            for f in sorted(tmp.rglob("*")):
                target = path / f.relative_to(tmp)
                if f.is_dir():
                    target.mkdir(exist_ok=True)
                else:
                    os.replace(f, target)
            shutil.rmtree(tmp, ignore_errors=True)
        fsync_dir(parent)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise OutputError(f"{path}: could not be written ({describe_os_error(exc)}); "
                          "nothing was changed there") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _default_mode() -> int:
    return 0o666 & ~_umask()


def atomic_write_bytes(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: Path | str, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, line endings exactly as given."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def check_output_file(path: Path | str, label: str, inputs: Iterable[Path | str] = (),
                      suffixes: Iterable[str] = ()) -> Path:
    """Check before any work that one file can be written at ``path``: not one of the
    command's ``inputs`` (symlinks resolved), not a folder, its folder creatable and
    writable, and (when given) one of ``suffixes``. ``label`` names the argument in
    messages. Creates nothing."""
    path = Path(path)
    allowed = tuple(suffixes)
    if allowed and path.suffix.lower() not in allowed:
        raise OutputError(f"{label} {path}: expected a file ending in "
                          f"{' or '.join(allowed)}")
    for source in inputs:
        if _same_file(path, Path(source)):
            raise OutputError(f"{label} {path}: that is an input of this command; "
                              "choose another path (inputs are never overwritten)")
        if Path(source).is_dir() and _inside(path, Path(source)):
            raise OutputError(f"{label} {path}: that is inside the input folder {source}; "
                              "choose a path outside it (inputs are never overwritten)")
    if path.is_dir():
        raise OutputError(f"{label} {path}: is a folder; expected a file path")
    _check_creatable(path.parent, label, path)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{label} {path}: the file is read-only")
    return path


def check_output_dir(path: Path | str, label: str, inputs: Iterable[Path | str] = (),
                     force: bool = False, force_flag: str = "force") -> Path:
    """Check before any work that a folder of outputs can be written at ``path``: not a
    file, not one of (or inside, or holding) the inputs, creatable and writable, and empty
    unless ``force`` (a non-empty folder may hold measurements). Creates nothing."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{label} {path}: is a file; expected a folder")
    for source in inputs:
        src = Path(source)
        if _same_file(path, src) or _inside(src, path) or (src.is_dir() and _inside(path, src)):
            raise OutputError(f"{label} {path}: that holds or is an input of this command "
                              f"({source}); choose another folder (inputs are never "
                              "overwritten)")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise OutputError(f"{label} {path}: the folder is not empty; choose a new folder, "
                          f"or pass {force_flag} to write into it")
    _check_creatable(path if path.is_dir() else path.parent, label, path)
    return path


def _inside(child: Path, parent: Path) -> bool:
    try:
        child.resolve().relative_to(parent.resolve())
    except ValueError:
        return False
    return True


def _check_creatable(folder: Path, label: str, path: Path) -> None:
    """The nearest existing ancestor of ``folder`` must be a writable folder."""
    probe = folder if str(folder) else Path(".")
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{label} {path}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{label} {path}: {probe} is not writable")
    try:  # the permission bits do not tell all (a read-only or virtual file system, root)
        os.rmdir(tempfile.mkdtemp(prefix=".ujtool-probe-", dir=probe))
    except OSError as exc:
        raise OutputError(f"{label} {path}: cannot create anything in {probe} "
                          f"({describe_os_error(exc)})") from None


def creatable(folder: Path) -> bool:
    """Whether ``folder`` is a writable folder or can be made one (a library's cache in
    a home that may be read-only)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return folder.is_dir() and os.access(folder, os.W_OK | os.X_OK)


def strict_json(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (JSON null): --json output is
    strict JSON, which has no NaN or Infinity."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [strict_json(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # numpy scalars and arrays
        return strict_json(obj.tolist())
    return obj
