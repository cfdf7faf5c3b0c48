"""Each notebook top to bottom at a size, as a new user runs it: seconds per notebook and
its longest cells.

    python benchmarks/notebooks.py [--size default|small|full] [--warm] [--only 01,06]
                                   [--baseline DIR]

Every notebook runs in a fresh kernel (``nbclient``, Matplotlib's Agg backend), one after
the other, in a temporary folder. Without ``--warm`` each starts from an empty
compilation cache of its own (``USVJAX_CACHE_DIR`` at a new folder: a new user's first
run); with ``--warm`` all share one folder, and each notebook runs twice, the second
run timed. ``--size`` sets ``USVJAX_NOTEBOOK_SIZE`` (the notebooks' "default" unless
told). The kernel's start is included; the figures are wall seconds on this machine.

``--baseline DIR``: a checkout of another commit (``git worktree add DIR COMMIT``); each
notebook then runs in this checkout and, right after it, DIR's notebook with DIR's
packages first on the kernel's path (``PYTHONPATH=DIR``), each from its own empty cache.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_PYTHONPATH = os.environ.get("PYTHONPATH")  # this checkout's runs keep the caller's


def run_notebook(path: Path, size: str, cache: Path, workdir: Path,
                 pythonpath: str | None = None) -> tuple[float, list]:  # fmt: skip
    """(seconds, [(seconds, first line of the cell)] longest first) of one execution."""
    import nbclient
    import nbformat

    os.environ.update(USVJAX_NOTEBOOK_SIZE=size, USVJAX_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    os.environ.pop("USVJAX_NOTEBOOK_SMALL", None)
    pythonpath = _PYTHONPATH if pythonpath is None else pythonpath
    if pythonpath is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = pythonpath  # the kernel inherits it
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
    p.add_argument("--baseline", metavar="DIR", type=Path,
                   help="another checkout: each notebook runs there after this one")  # fmt: skip
    args = p.parse_args(argv)
    if args.baseline is not None and not (args.baseline / "notebooks").is_dir():
        p.error(f"--baseline {args.baseline}: no notebooks/ folder there")
    checkouts = [("", ROOT, None)]
    if args.baseline is not None:
        base = args.baseline.resolve()
        checkouts.append(("baseline ", base, str(base)))
    wanted = {s.strip() for s in args.only.split(",") if s.strip()}
    paths = [q for q in sorted((ROOT / "notebooks").glob("*.ipynb"))
             if not wanted or q.name[:2] in wanted]  # fmt: skip
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            for label, checkout, pythonpath in checkouts:
                name = f"{label}{path.stem}"
                nb = checkout / "notebooks" / path.name
                tag = label.strip() or "this"
                cache = Path(tmp) / (f"cache-{tag}" if args.warm else f"cache-{tag}-{path.stem}")
                workdir = Path(tmp) / f"work-{tag}-{path.stem}"
                workdir.mkdir()
                if args.warm:
                    run_notebook(nb, args.size, cache, workdir, pythonpath)
                seconds, cells = run_notebook(nb, args.size, cache, workdir, pythonpath)
                rows.append((name, seconds, cells))
                top = "; ".join(f"{s:.0f} s {c}" for s, c in cells[:2])
                print(f"{name}: {seconds:.1f} s (longest cells: {top})", flush=True)
    print(f"\n| notebook ({args.size}, {'warm' if args.warm else 'empty'} cache) | seconds |")
    print("|---|---|")
    for name, seconds, _ in rows:
        print(f"| {name} | {seconds:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
