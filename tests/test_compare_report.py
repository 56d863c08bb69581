"""compare.report: index.html and figures exist, are referenced, non-empty and correctly sized."""

import math
import re

import numpy as np
import pytest

from hardpack import Packing, near_pairs
from compare.report import write_report


def fcc_perturbed(rng, n_cells=4, a=1.0, amp=0.01):
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.array([[i, j, k] for i in range(n_cells) for j in range(n_cells) for k in range(n_cells)])
    pos = ((g[:, None, :] + base[None]) * a).reshape(-1, 3) + rng.normal(scale=amp, size=(4 * n_cells ** 3, 3))
    return Packing(pos, a / (2.0 * math.sqrt(2.0)) * 0.97, n_cells * a)


def test_report(tmp_path, rng):
    import matplotlib.image

    p1 = fcc_perturbed(rng)
    p1.info["protocol"] = "rlp"
    p2 = fcc_perturbed(rng, amp=0.015)     # 0.02 gave one pair overlapping by 10.7 % (refused, > 10 %)
    i, j, gap, rij = near_pairs(p2.positions, p2.radii, p2.box, 0.05)
    p2.set_contacts({"i": i, "j": j, "fn": rij})
    p2.info.update(mu=0.5, protocol="rcp")
    path = tmp_path / "sub" / "h.h5"
    path.parent.mkdir()
    p1.write(path)
    index = write_report([path, p2], tmp_path / "report", progress=False, snapshot_size=(160, 120))
    text = index.read_text()
    pngs = re.findall(r"src='([^']+\.png)'", text)
    assert {"phase_diagram.png", "gz.png", "coordination_mu.png", "voronoi_hist.png", "ws.png"} <= set(pngs)
    assert "snapshot_0.png" in pngs and "snapshot_1.png" in pngs
    for name in pngs:
        img = matplotlib.image.imread(tmp_path / "report" / name)
        assert img.shape[0] >= 100 and img.shape[1] >= 100
        assert np.ptp(img[..., :3]) > 0.2                  # not blank
    snap = matplotlib.image.imread(tmp_path / "report" / "snapshot_0.png")
    assert snap.shape[:2] == (120, 160)
    assert "http" not in re.sub(r"<p>Theory.*?</p>", "", text, flags=re.S)   # no external resources
    assert (tmp_path / "report" / "table.json").stat().st_size > 100
    assert text.count("<tr>") == 3


def test_report_needs_inputs(tmp_path):
    with pytest.raises(ValueError, match="no packings"):
        write_report([], tmp_path)
