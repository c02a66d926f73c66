"""Atomic file and folder output that never destroys what nestdesign did not write.

Files go to a temporary sibling and are renamed into place.  An output **folder** is built in a
temporary sibling ``.<name>.<pid>.<random>.tmp`` and swapped in as a whole, so a folder never mixes
files of two runs.  The finished folder holds a marker ``.nestdesign-output`` (JSON) listing the
entries nestdesign wrote; an existing target is replaced only when it is empty or everything in it
is listed in its marker.  A target that is a file, or a folder holding anything else (a user's
file, the input spec), is refused with :class:`~nestdesign.errors.OutputError` before any work.
Temporary siblings left by a killed run (their process gone) are removed on the next run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from nestdesign.errors import OutputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_directory", "check_output_folder",
           "MARKER", "clean_stale_temporaries"]

#: marker file naming the entries of a folder written by nestdesign
MARKER = ".nestdesign-output"
MARKER_SCHEMA = "nestdesign-output"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's live process
        return True
    return True


def clean_stale_temporaries(path: str | Path) -> list[Path]:
    """Remove ``.<name>.<pid>.*.tmp`` siblings of ``path`` whose process is gone (and legacy
    ``.<name>.*.tmp`` / ``.<name>.old.<pid>`` leftovers without a live pid).  Returns what was removed."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return []
    pat = re.compile(r"^\." + re.escape(path.name) + r"\.(?:old\.)?(?:(\d+)\.)?[^/]*?(?:\.tmp)?$")
    removed = []
    for entry in parent.iterdir():
        m = pat.match(entry.name)
        if not m or not (entry.name.endswith(".tmp") or ".old." in entry.name):
            continue
        pid = m.group(1)
        if pid is not None and _pid_alive(int(pid)):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then replace).

    Raises
    ------
    OutputError
        When ``path`` is an existing folder.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; expected a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file normal permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode(encoding))


def _marker_entries(folder: Path) -> set[str] | None:
    try:
        doc = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(doc, dict) or doc.get("schema") != MARKER_SCHEMA or not isinstance(doc.get("entries"), list):
        return None
    return {str(x) for x in doc["entries"]}


def check_output_folder(path: str | Path) -> Path:
    """Refuse an output target that nestdesign may not replace (see the module docstring).

    Returns the path; raises :class:`~nestdesign.errors.OutputError` (one line) for a file, a
    non-folder, or a folder with entries its marker does not list.
    """
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(f"{path}: exists and is not a folder; give a new folder name")
        entries = {e.name for e in path.iterdir()} - {MARKER}
        if entries:
            listed = _marker_entries(path)
            foreign = sorted(entries - listed) if listed is not None else sorted(entries)
            if foreign:
                shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
                raise OutputError(
                    f"{path}: folder holds files nestdesign did not write ({shown}); "
                    "choose a new folder or empty it"
                )
    return path


@contextmanager
def atomic_directory(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``path`` as a whole if the block completes.

    ``path`` is checked first (:func:`check_output_folder`); on an exception the temporary folder
    is removed and ``path`` is left as it was.  The new folder gets the marker listing its entries.
    """
    path = check_output_folder(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_temporaries(path)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
    try:
        yield tmp
        entries = sorted(e.name for e in tmp.iterdir() if e.name != MARKER)
        (tmp / MARKER).write_text(json.dumps({"schema": MARKER_SCHEMA, "entries": entries}) + "\n",
                                  encoding="utf-8")
        check_output_folder(path)  # again: something may have appeared while we worked
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old.{os.getpid()}.tmp")
        os.replace(path, old)
    os.replace(tmp, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
