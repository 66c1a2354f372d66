"""Bit-identity check for refactors: a SHA-256 of every preset's exported traces.

Run ``python bench/trace_digest.py > before.txt`` on the old tree and ``> after.txt`` on the new
one, then ``diff before.txt after.txt``: a line differs only if some run's signals changed in some
bit. Each line is ``preset  digest  arrays  values``; the digest covers every array of the
``ftsmc run --out x.npz`` export (names, dtypes, shapes and raw bytes, in name order).
"""

from __future__ import annotations

import hashlib
import io
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ftsmc.core import load_preset, preset_names, simulate_all  # noqa: E402
from ftsmc.core.export import traces_to_npz_bytes  # noqa: E402


def digest(name: str) -> tuple[str, int, int]:
    arrays = np.load(io.BytesIO(traces_to_npz_bytes(simulate_all(load_preset(name)))), allow_pickle=False)
    h = hashlib.sha256()
    values = 0
    for key in sorted(arrays.files):
        a = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
        values += a.size
    return h.hexdigest(), len(arrays.files), values


def main() -> None:
    for name in preset_names():
        d, n, values = digest(name)
        print(f"{name:14s} {d}  {n} arrays  {values} values", flush=True)


if __name__ == "__main__":
    main()
