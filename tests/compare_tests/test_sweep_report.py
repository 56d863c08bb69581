"""compare.sweep.report: the report of a sweep takes the workers' analysis rows from the index."""

import json
import math

from helpers import fcc_positions

from compare.analyze import ROW_KEYS, analyze
from compare.sweep.index import json_clean
from compare.sweep.report import draw_report, report_rows
from hardpack import Packing, near_pairs


class Events:
    enabled = False

    def __init__(self):
        self.lines = []

    def event(self, text):
        self.lines.append(text)


def index_row(rid, kind, status, analysis, mu=None):
    return {
        "id": rid,
        "kind": kind,
        "status": status,
        "path": f"packings/{rid}.h5",
        "analysis": analysis,
        "n": 256,
        "seed": 1,
        "mu": mu,
    }


def test_rows_of_finished_relaxations_with_the_file_and_nan_restored(tmp_path):
    full = {k: 1.5 for k in ROW_KEYS if k != "file"} | {"k_gamma": None, "Z_forces": None, "mu": None}
    rows = [
        index_row("ls_n20_s1", "ls", "done", full),
        index_row("rcp_n20_s1_mu0", "rcp", "done", full),
        index_row("rlp_n20_s1_mu0", "rlp", "unconverged", full),
        index_row("rlp_n20_s1_mu1", "rlp", "failed", None),
    ]
    paths, analysed = report_rows(tmp_path, rows)
    assert paths == [tmp_path / "packings" / "rcp_n20_s1_mu0.h5", tmp_path / "packings" / "rlp_n20_s1_mu0.h5"]
    assert [a["file"] for a in analysed] == [str(p) for p in paths]
    assert math.isnan(analysed[0]["k_gamma"])  # a float: null in JSON is NaN
    assert analysed[0]["Z_forces"] is None and analysed[0]["mu"] is None  # None is a value of these
    assert rows[1]["analysis"]["k_gamma"] is None and "file" not in rows[1]["analysis"]  # index rows untouched

    partial = [index_row("rcp_n20_s1_mu0", "rcp", "done", full), index_row("rcp_n20_s1_mu1", "rcp", "done", {"N": 20})]
    paths, analysed = report_rows(tmp_path, partial)  # a custom analyzer, or [analysis] enabled = false
    assert len(paths) == 2 and analysed is None


def test_report_uses_the_index_rows_and_analyses_no_file_again(tmp_path, rng, monkeypatch):
    """The table of the report is the index's analysis; compare.analyze is not called."""
    import compare.render
    import compare.report

    (tmp_path / "packings").mkdir()
    rows = []
    for k in range(2):
        pos = fcc_positions(4) + rng.normal(scale=0.01, size=(256, 3))
        p = Packing(pos, 0.97 / (2 * math.sqrt(2)), 4.0, info={"mu": float(k), "protocol": "rcp"})
        i, j, _, rij = near_pairs(p.positions, p.radii, p.box, 0.05)
        p.set_contacts({"i": i, "j": j, "fn": rij})  # a force network, as relaxed packings carry
        rid = f"rcp_n256_s1_mu{k}"
        p.write(tmp_path / "packings" / f"{rid}.h5")
        rows.append(index_row(rid, "rcp", "done", json_clean(analyze(p, progress=False, dr=0.05)), mu=float(k)))

    def refuse(*args, **kwargs):
        raise AssertionError("the sweep report analysed a packing again")

    def no_window(*args, **kwargs):
        raise compare.render.RenderError("no snapshots in this test")

    monkeypatch.setattr(compare.report, "analyze", refuse)
    monkeypatch.setattr(compare.render, "render", no_window)
    events = Events()
    dest, error = draw_report(tmp_path, rows, events, {"dr": 0.05})
    assert (dest, error) == (tmp_path / "report", None)
    assert events.lines == [f"report written to {dest}"]
    table = json.loads((dest / "table.json").read_text())
    assert [r["file"] for r in table] == [str(tmp_path / r["path"]) for r in rows]
    assert [{k: v for k, v in r.items() if k != "file"} for r in table] == [
        {k: v for k, v in r["analysis"].items() if k != "file"} for r in rows
    ]
    assert table[0]["Z_source"] == "forces" and table[0]["dr"] == 0.05
    assert "Snapshots skipped: no snapshots in this test" in (dest / "index.html").read_text()
    # the seed averages beside it: one group per (N, line, μ), the mean of the index's φ
    summary = json.loads((dest / "summary.json").read_text())
    groups = {(r["n"], r["kind"], r["mu"]) for r in rows}
    assert len(summary) == len(groups)
    assert (dest / "summary.md").read_text().startswith("| N | line | μ |")
