"""The share of isolated particles (rbcsph.diagnostics.isolated: fewer than 5 others closer than 2.4 initial
spacings) against a brute-force count, and as ``summary.json`` records it (``"isolated_share"``): sampled at
every snapshot, the same after a resume as in one go."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.diagnostics.isolated import FEWER_THAN, WITHIN, isolated_flags, isolated_share
from rbcsph.io import SnapshotFile
from rbcsph.solver.runner import run_case

DX = 0.0228


def brute_force_share(pos: np.ndarray, spacing: float) -> float:
    """Every pair's distance, O(N^2): the definition itself."""
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(axis=2)
    others = (d2 < (WITHIN * spacing) ** 2).sum(axis=1) - 1
    return float(np.mean(others < FEWER_THAN))


def test_flags_match_the_brute_force_count_on_random_points():
    rng = np.random.default_rng(7)
    for n, side in ((800, 0.5), (1500, 0.5), (400, 2.0)):  # dense, medium, sparse
        pos = rng.random((n, 3)) * side
        share = isolated_share(pos, 0.01)
        assert share == brute_force_share(pos, 0.01)
    assert isolated_share(np.zeros((0, 3)), 0.01) == 0.0


def test_the_radius_is_strict_and_the_count_excludes_the_particle():
    """A line of particles 2.4 dx apart: none within the radius (strict <); with a radius a hair larger the
    inner ones have two others, the ends one (isolated when fewer than 2 are asked for);
    a block of 2 x 2 x 2 on the lattice: each particle has 7 others within 2.4 dx, none is isolated."""
    line = np.zeros((6, 3))
    line[:, 0] = np.arange(6) * WITHIN
    assert isolated_flags(line, WITHIN).tolist() == [1] * 6
    assert isolated_flags(line, WITHIN + 1e-9, fewer_than=2).tolist() == [1, 0, 0, 0, 0, 1]
    block = np.array([[i, j, k] for i in range(2) for j in range(2) for k in range(2)], dtype=float)
    assert isolated_share(block, 1.0) == 0.0
    assert isolated_flags(block, 2.0, fewer_than=8).tolist() == [1] * 8  # 7 others: fewer than 8


def _case(t_end: float):
    """The coarse dam break (500 particles) and two particles on the floor at the far end, each the other's
    only neighbour: 2 of 502 isolated at t = 0."""
    column = "{lo=[0, 0, 0], hi=[0.114, 0.228, 0.228], spacing=0.0228}"
    pair = "{lo=[0.38, 0, 0], hi=[0.4028, 0.0456, 0.0228], spacing=0.0228}"
    return with_spacing(load_case("dam-break", [f"fluid=[{column}, {pair}]", f"solver.t_end={t_end}",
                                                "output.snapshot_every=0.01", "output.vtk=false"]), DX)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("isolated")
    return out, run_case(_case(0.03), out, progress=False, figures=False)


def test_summary_records_the_share_at_every_snapshot(whole):
    out, summary = whole
    entry = summary["isolated_share"]
    with SnapshotFile(out / "snapshots.h5", "r") as f:
        shares = []
        for step in f.steps():
            _, t, arrays = f.read_snapshot(step)
            shares.append((t, brute_force_share(arrays["pos"], DX)))
    assert len(shares) == entry["snapshots"] == 4  # t = 0, 0.01, 0.02, 0.03
    assert shares[0][1] == 2 / 502
    assert entry["end"] == shares[-1][1]
    assert entry["largest"] == max(s for _, s in shares)
    assert entry["t_largest_s"] == pytest.approx(max(shares, key=lambda s: s[1])[0])
    assert json.loads((out / "summary.json").read_text())["isolated_share"] == entry


def test_resumed_run_gives_the_same_entry(whole, tmp_path):
    _, summary = whole
    run_case(_case(0.01), tmp_path, progress=False, figures=False)
    resumed = run_case(_case(0.03), tmp_path, resume=True, progress=False, figures=False)
    assert resumed["isolated_share"] == summary["isolated_share"]
