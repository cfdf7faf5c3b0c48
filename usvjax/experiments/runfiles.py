"""Result files: atomic writes, strict JSON, output folders, data-only archives, manifests.

Every file usvjax writes goes through :func:`atomic_write`: a temporary file in the same
folder, flushed and fsynced, then renamed over the target, so a reader (or a resumed
run) sees either the old file or the whole new one, never half of it. The temporary is
removed if writing fails; temporaries left by a process that was killed are removed by
:func:`prepare_output_folder`.

JSON is strict (RFC 8259): NaN and infinity are written as ``null`` and
``allow_nan=False`` guards the rest, so JavaScript's ``JSON.parse`` and other strict
parsers read every file. Archives are ``.npz`` of plain numeric or string arrays, read
with ``allow_pickle=False``: a data file never runs code.
"""

from __future__ import annotations

import json
import math
import os
import socket
import zipfile
from pathlib import Path

import numpy as np

__all__ = [
    "atomic_write",
    "save_figure",
    "write_json",
    "dumps",
    "json_safe",
    "prepare_output_folder",
    "read_npz",
    "UnreadableFile",
    "config_differences",
    "check_manifest",
    "name_keys",
]

_TMP_MARK = ".tmp-"


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}{_TMP_MARK}{socket.gethostname()}-{os.getpid()}")


def atomic_write(path: str | Path, data: bytes | str | None = None, *, writer=None) -> None:
    """Write ``data`` (or call ``writer(fh)``) to a temporary, fsync, rename onto ``path``."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        with open(tmp, "wb") as fh:
            if writer is not None:
                writer(fh)
            else:
                fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Atomically write a matplotlib figure (its format from the suffix of ``path``)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    atomic_write(path, writer=lambda fh: fig.savefig(fh, dpi=dpi, format=fmt))
    return path


def json_safe(obj):
    """``obj`` with NaN/inf floats as None and NumPy scalars/arrays as Python values."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj, indent: int | None = 2) -> str:
    """Strict JSON text: non-finite numbers become ``null``; anything else non-JSON raises."""
    return json.dumps(json_safe(obj), indent=indent, allow_nan=False)


def write_json(path: str | Path, obj) -> None:
    """Atomically write ``obj`` as strict JSON (see :func:`dumps`)."""
    atomic_write(path, dumps(obj) + "\n")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove temporaries of dead processes on this host (a killed run leaves them).

    Names end in ``.tmp-HOST-PID`` (or ``.tmp-PID``, as earlier versions wrote them); a
    temporary of another host, or of a live process, may be a write in progress.
    """
    host = socket.gethostname()
    for p in folder.glob(f".*{_TMP_MARK}*"):
        tail = p.name.rpartition(_TMP_MARK)[2]
        owner, _, pid = tail.rpartition("-")
        if pid.isdigit() and owner in ("", host) and not _pid_alive(int(pid)):
            p.unlink(missing_ok=True)


def prepare_output_folder(out: str | Path) -> Path:
    """Create ``out`` if needed and prove it writable; ``ValueError`` naming it if not."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = _tmp_name(out / "write-probe")
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"cannot write to output folder {str(out)!r}: {err}") from None
    _remove_stale_temporaries(out)
    return out


class UnreadableFile(ValueError):
    """A result file that exists but cannot be read (truncated, corrupt, not an archive)."""


def read_npz(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of a data-only ``.npz`` (no pickle); :class:`UnreadableFile` if broken."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {k: archive[k] for k in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as err:
        raise UnreadableFile(f"cannot read {str(path)!r}: {err}") from None


def config_differences(held: dict, wanted: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two JSON-like configurations."""
    out = []
    for key in sorted(set(held) | set(wanted)):
        a, b = held.get(key, "<missing>"), wanted.get(key, "<missing>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}")
    return out


def check_manifest(path: Path, wanted: dict, what: str) -> bool:
    """Compare the manifest at ``path`` with ``wanted``; True if it exists and matches.

    Raises ``ValueError`` naming the differing keys if it holds another configuration,
    or naming the file if it cannot be read. False if there is no manifest yet.
    """
    if not path.exists():
        return False
    try:
        held = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(
            f"cannot read {str(path)!r} ({err}); delete it or use a new --out folder"
        ) from None
    if not isinstance(held, dict):
        raise ValueError(f"{str(path)!r} is not a {what} manifest; use a new --out folder")
    diff = config_differences(held, wanted)
    if diff:
        raise ValueError(
            f"{path.parent} holds another {what} (different {name_keys(diff)}); "
            "use a new --out folder or delete the old one"
        )
    return True


def name_keys(keys: list[str], most: int = 6) -> str:
    """``a, b, c`` or ``a, b, c and 4 more``: differing keys in one line, shallowest first."""
    keys = sorted(keys, key=lambda k: (k.count("."), k))
    shown = ", ".join(keys[:most])
    return shown if len(keys) <= most else f"{shown} and {len(keys) - most} more"
