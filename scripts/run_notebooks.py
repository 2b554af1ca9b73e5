#!/usr/bin/env python3
"""Executes the notebooks of a folder headless and checks that they are committed clean.

    run_notebooks.py [--timeout S] NOTEBOOK_OR_FOLDER ...

For each .ipynb: the committed file must hold no outputs and no execution counts (so that diffs
show code, not results); then every cell is run in a fresh `python3` kernel (Debian's
python3-nbclient and python3-ipykernel) with the environment of this process (PYTHONPATH to
the build's Python package, MAGLEV_BINARY to its CLI) and the notebook's folder as the working
directory. The executed copy is not written back. A cell that raises fails the run with the
cell's traceback. Exit status 0 when every notebook ran, 1 otherwise. (The `examples.notebooks`
ctest entry; docs/python.md.)
"""

import argparse
import os
import pathlib
import sys
import time

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

# Headless: figures go to the inline backend's PNGs in the (discarded) outputs.
MPL_ENV = {"MPLBACKEND": "module://matplotlib_inline.backend_inline"}


def dirty_cells(nb):
    """Indices of code cells that carry outputs or an execution count."""
    return [i for i, c in enumerate(nb.cells)
            if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+", type=pathlib.Path)
    ap.add_argument("--timeout", type=int, default=300, help="per cell [s]")
    args = ap.parse_args()
    books = []
    for p in args.paths:
        books += sorted(p.glob("*.ipynb")) if p.is_dir() else [p]
    if not books:
        print("run_notebooks: no notebooks found", file=sys.stderr)
        return 1
    os.environ.update(MPL_ENV)  # inherited by the kernels
    os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # ipykernel's debugger note
    # The kernels run in the notebook's folder: relative PYTHONPATH entries are made absolute.
    if os.environ.get("PYTHONPATH"):
        os.environ["PYTHONPATH"] = os.pathsep.join(
            str(pathlib.Path(p).resolve()) for p in os.environ["PYTHONPATH"].split(os.pathsep) if p)
    failed = 0
    for book in books:
        nb = nbformat.read(book, as_version=4)
        dirty = dirty_cells(nb)
        if dirty:
            print(f"{book}: committed with outputs in code cells {dirty}; clear them "
                  "(jupyter nbconvert --clear-output --inplace)", file=sys.stderr)
            failed += 1
            continue
        t0 = time.monotonic()
        client = NotebookClient(nb, timeout=args.timeout, kernel_name="python3",
                                resources={"metadata": {"path": str(book.parent.resolve())}})
        try:
            client.execute()
        except CellExecutionError as e:
            print(f"{book}: a cell failed:\n{e}", file=sys.stderr)
            failed += 1
            continue
        cells = sum(c.cell_type == "code" for c in nb.cells)
        print(f"{book}: {cells} code cells ran in {time.monotonic() - t0:.1f} s")
    print(f"{len(books) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
