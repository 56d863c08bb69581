"""compare.report: index.html and figures exist, are referenced, non-empty and correctly sized."""

import math
import re

import numpy as np
import pytest
from helpers import fcc_positions

from compare.report import write_report
from hardpack import Packing, near_pairs


def fcc_perturbed(rng, n_cells=4, a=1.0, amp=0.01):
    pos = fcc_positions(n_cells, a) + rng.normal(scale=amp, size=(4 * n_cells**3, 3))
    return Packing(pos, a / (2.0 * math.sqrt(2.0)) * 0.97, n_cells * a)


def test_report(tmp_path, rng):
    import matplotlib.image

    p1 = fcc_perturbed(rng)
    p1.info["protocol"] = "rlp"
    p2 = fcc_perturbed(rng, amp=0.015)  # 0.02 gave one pair overlapping by 10.7 % (refused, > 10 %)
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
        assert np.ptp(img[..., :3]) > 0.2  # not blank
    snap = matplotlib.image.imread(tmp_path / "report" / "snapshot_0.png")
    assert snap.shape[:2] == (120, 160)
    assert "http" not in re.sub(r"<p>Theory.*?</p>", "", text, flags=re.S)  # no external resources
    assert (tmp_path / "report" / "table.json").stat().st_size > 100
    assert text.count("<tr>") == 3


def test_report_needs_inputs(tmp_path):
    with pytest.raises(ValueError, match="no packings"):
        write_report([], tmp_path)


def test_report_from_given_rows_analyses_nothing_and_draws_the_same(tmp_path, rng, monkeypatch):
    """``rows=`` (a sweep's index rows): no packing is analysed again, and the table, the page and
    every figure are byte for byte those of the report that analyses the files itself."""
    import json

    import compare.report as report_module
    from compare.analyze import analyze

    paths = []
    for k, (amp, protocol) in enumerate(((0.01, "rlp"), (0.015, "rcp"))):
        p = fcc_perturbed(rng, amp=amp)
        i, j, gap, rij = near_pairs(p.positions, p.radii, p.box, 0.05)
        p.set_contacts({"i": i, "j": j, "fn": rij})  # a force network, as relaxed packings carry
        p.info.update(mu=0.1 * k, protocol=protocol)
        paths.append(tmp_path / f"p{k}.h5")
        p.write(paths[-1])
    write_report(paths, tmp_path / "analysed", snapshots=False, progress=False)
    rows = [analyze(path, progress=False) for path in paths]

    def refuse(*args, **kwargs):
        raise AssertionError("write_report(rows=...) analysed a packing again")

    monkeypatch.setattr(report_module, "analyze", refuse)
    write_report(paths, tmp_path / "given", rows=rows, snapshots=False, progress=False)

    def table(folder):
        return [
            {k: v for k, v in r.items() if k != "timings"}
            for r in json.loads((tmp_path / folder / "table.json").read_text())
        ]

    assert table("given") == table("analysed")
    for name in ("index.html", "phase_diagram.png", "gz.png", "coordination_mu.png", "voronoi_hist.png", "ws.png"):
        assert (tmp_path / "given" / name).read_bytes() == (tmp_path / "analysed" / name).read_bytes(), name
    with pytest.raises(ValueError, match="one row per input"):
        write_report(paths, tmp_path / "bad", rows=rows[:1], snapshots=False, progress=False)
