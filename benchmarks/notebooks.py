"""Each notebook top to bottom at a size, as a new user runs it: seconds per notebook and
its longest cells.

    python benchmarks/notebooks.py [--size default|small|full] [--warm] [--only 01,06]

Every notebook runs in a fresh kernel (``nbclient``, Matplotlib's Agg backend), one after
the other, in a temporary folder. Without ``--warm`` each starts from an empty
compilation cache of its own (``USVJAX_CACHE_DIR`` at a new folder: a new user's first
run); with ``--warm`` all share one folder, and each notebook runs twice, the second
run timed. ``--size`` sets ``USVJAX_NOTEBOOK_SIZE`` (the notebooks' "default" unless
told). The kernel's start is included; the figures are wall seconds on this machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_notebook(path: Path, size: str, cache: Path, workdir: Path) -> tuple[float, list]:
    """(seconds, [(seconds, first line of the cell)] longest first) of one execution."""
    import nbclient
    import nbformat

    os.environ.update(USVJAX_NOTEBOOK_SIZE=size, USVJAX_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    os.environ.pop("USVJAX_NOTEBOOK_SMALL", None)
    nb = nbformat.read(path, as_version=4)
    cells = []

    class Timed(nbclient.NotebookClient):
        async def async_execute_cell(self, cell, cell_index, *args, **kwargs):
            t0 = time.perf_counter()
            out = await super().async_execute_cell(cell, cell_index, *args, **kwargs)
            if cell.cell_type == "code":
                first = next((s for s in cell.source.splitlines() if s.strip()), "")
                cells.append((time.perf_counter() - t0, f"[{cell_index}] {first[:60]}"))
            return out

    client = Timed(nb, timeout=1800, kernel_name="python3",
                   resources={"metadata": {"path": str(workdir)}})  # fmt: skip
    t0 = time.perf_counter()
    client.execute()
    return time.perf_counter() - t0, sorted(cells, reverse=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="default", choices=["default", "small", "full"])
    p.add_argument("--warm", action="store_true", help="one shared cache, the second run timed")
    p.add_argument("--only", default="", help="notebook numbers, e.g. 01,06")
    args = p.parse_args(argv)
    wanted = {s.strip() for s in args.only.split(",") if s.strip()}
    paths = [q for q in sorted((ROOT / "notebooks").glob("*.ipynb"))
             if not wanted or q.name[:2] in wanted]  # fmt: skip
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        shared = Path(tmp) / "cache-shared"
        for path in paths:
            cache = shared if args.warm else Path(tmp) / f"cache-{path.stem}"
            workdir = Path(tmp) / path.stem
            workdir.mkdir()
            if args.warm:
                run_notebook(path, args.size, cache, workdir)
            seconds, cells = run_notebook(path, args.size, cache, workdir)
            rows.append((path.stem, seconds, cells))
            top = "; ".join(f"{s:.0f} s {name}" for s, name in cells[:2])
            print(f"{path.stem}: {seconds:.1f} s (longest cells: {top})", flush=True)
    print(f"\n| notebook ({args.size}, {'warm' if args.warm else 'empty'} cache) | seconds |")
    print("|---|---|")
    for stem, seconds, _ in rows:
        print(f"| {stem} | {seconds:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
