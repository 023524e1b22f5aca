"""Shared fixtures of the Python package's tests (run by `make test`)."""

from __future__ import annotations

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# A small map-a (the demo's size) and a curriculum sized to update within a
# few seconds: the loop's behaviour, not the paper's sizes.
SMALL_MAP_A = {
    "preset": "map-a",
    "map_a": {"length_m": 16.0, "width_m": 10.0, "obstacles": 14, "bands": 7, "margin_m": 1.2},
}
SMALL_CURRICULUM = {
    "update_every_iterations": 8,
    "min_update_gap_iterations": 1,
    "queue_size": 1024,
    "min_labels_per_class": 48,
}


@pytest.fixture(scope="session")
def tacl_bin() -> str:
    """The `tacl` program of this checkout (`make test` builds it)."""
    for p in (os.environ.get("TACL_BIN"), ROOT / "target/debug/tacl", ROOT / "target/release/tacl"):
        if p and pathlib.Path(p).is_file():
            return str(p)
    found = shutil.which("tacl")
    if found:
        return found
    pytest.fail("no tacl program: build it with `cargo build -p tacl-cli` or set TACL_BIN")


@pytest.fixture(scope="session")
def small_terrain():
    import tacl

    return tacl.Terrain({"map": SMALL_MAP_A, "curriculum": SMALL_CURRICULUM})
