"""A sweep's folder: the manifest ``sweep.json`` and one ``chunk_NNNNN.npz`` per chunk.

Every chunk file carries the sweep's configuration (the manifest's JSON, as a string
array) beside its arrays, so a chunk is adopted on resume only if it was computed
under the very configuration of the run at hand, with or without ``sweep.json``. A
chunk that cannot be read (truncated, corrupt, missing fields) is named on stderr and
computed again; a chunk of another configuration is refused with the differing keys.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from usvjax.experiments.runfiles import (
    UnreadableFile,
    atomic_write,
    config_differences,
    name_keys,
    read_npz,
)

__all__ = ["chunk_path", "write_chunk", "read_chunk", "chunks_to_compute", "load_chunks"]

_CONFIG_KEY = "__config__"


def chunk_path(out: Path, c: int) -> Path:
    return out / f"chunk_{c:05d}.npz"


def write_chunk(out: Path, c: int, record: dict, manifest_json: str) -> None:
    """Atomically write chunk ``c``'s arrays with the configuration they came from."""
    arrays = dict(record, **{_CONFIG_KEY: np.array(manifest_json)})
    atomic_write(chunk_path(out, c), writer=lambda fh: np.savez(fh, **arrays))


def read_chunk(out: Path, c: int, manifest: dict, rows: int, fields) -> dict[str, np.ndarray]:
    """Chunk ``c``'s arrays; ``UnreadableFile`` if broken, ``ValueError`` if foreign."""
    path = chunk_path(out, c)
    data = read_npz(path)
    if _CONFIG_KEY not in data:
        raise ValueError(
            f"{path} carries no configuration (written by an older usvjax or another "
            "program); use a new --out folder or delete it"
        )
    try:
        held = json.loads(str(data.pop(_CONFIG_KEY)))
    except ValueError as err:
        raise UnreadableFile(f"cannot read the configuration in {str(path)!r}: {err}") from None
    diff = config_differences(held, manifest)
    if diff:
        raise ValueError(
            f"{path} belongs to another sweep (different {name_keys(diff)}); "
            "use a new --out folder or delete the old one"
        )
    missing = sorted(set(fields) - set(data))
    bad_rows = [k for k, v in data.items() if v.shape[:1] != (rows,)]
    if missing or bad_rows:
        raise UnreadableFile(
            f"{path} is incomplete (missing {missing[:3]}, wrong length {bad_rows[:3]})"
        )
    return data


def chunks_to_compute(out: Path, mine, manifest: dict, rows_of, fields) -> list[int]:
    """The chunks of ``mine`` without a readable file of this configuration."""
    todo = []
    for c in mine:
        if not chunk_path(out, c).exists():
            todo.append(c)
            continue
        try:
            read_chunk(out, c, manifest, rows_of(c), fields)
        except UnreadableFile as err:
            print(f"sweep: {err}; computing it again", file=sys.stderr, flush=True)
            todo.append(c)
    return todo


def load_chunks(out: Path, n_chunks: int, manifest: dict, rows_of, fields) -> dict:
    """Every chunk, checked, concatenated in sample order."""
    parts = [read_chunk(out, c, manifest, rows_of(c), fields) for c in range(n_chunks)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def wait_for_chunks(out: Path, n_chunks: int, timeout: float) -> None:
    """Wait until every chunk file of ``out`` exists (the other processes' work).

    Args:
        out: the run folder.
        n_chunks: how many chunks the sweep has.
        timeout: seconds before a ``TimeoutError``.
    """
    deadline = time.monotonic() + timeout
    while True:
        missing = [c for c in range(n_chunks) if not chunk_path(out, c).exists()]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"chunks {missing[:5]}... never appeared in {out}")
        time.sleep(0.5)
