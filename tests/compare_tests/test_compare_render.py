"""compare.render: off-screen images — sizes, non-empty content, colour ranges (never pixels)."""

import numpy as np
import pytest
from helpers import fcc

from compare import render as rmod
from hardpack import Packing, near_pairs


@pytest.fixture(scope="module")
def relaxed():
    p = fcc(4)
    rng = np.random.default_rng(7)
    i, j, gap, rij = near_pairs(p.positions, p.radii, p.box, 1e-9)
    mag = rng.exponential(1.0, i.size)
    mag[::5] = 0.0  # zero-force contacts
    fn = rij / np.linalg.norm(rij, axis=1)[:, None] * mag[:, None]
    return Packing(p.positions, p.radii, p.box, contacts={"i": i, "j": j, "fn": fn})


def non_background(img):
    return np.mean(np.any(img < 250, axis=2))


def test_sphere_image(tmp_path):
    import matplotlib.image

    img = rmod.render(fcc(4), tmp_path / "a.png", window_size=(240, 160), color="radius")
    assert img.shape == (160, 240, 3) and img.dtype == np.uint8
    assert 0.05 < non_background(img) < 0.95
    back = matplotlib.image.imread(tmp_path / "a.png")
    assert back.shape[:2] == (160, 240)


def test_force_chains_and_colour_range(relaxed):
    # spheres coloured by Z_i: with a varied force network several colours of the map appear
    img = rmod.render(relaxed, window_size=(200, 200), color="Z", forces=True, show_scalar_bar=False)
    assert img.shape == (200, 200, 3)
    fg = img[np.any(img < 250, axis=2)].astype(int)
    assert fg.shape[0] > 400
    assert np.ptp(fg, axis=0).max() > 60  # more than one colour
    # reddish force tubes are present (firebrick = (178, 34, 34))
    red = (fg[:, 0] > 120) & (fg[:, 1] < 80) & (fg[:, 2] < 80)
    assert red.sum() > 20


def test_bad_arguments():
    with pytest.raises(ValueError, match="color"):
        rmod.render(fcc(4), color="pressure")
    with pytest.raises(ValueError, match="contact table"):
        rmod.render(fcc(4), forces=True)
    with pytest.raises(ValueError, match="window_size"):
        rmod.render(fcc(4), window_size=(4, 4))


def test_missing_library_message(monkeypatch):
    monkeypatch.setattr(rmod, "_PROBED", [])
    monkeypatch.setattr(rmod, "_PROBE", "raise SystemExit('no EGL display')")
    with pytest.raises(rmod.RenderError, match="libEGL.so.1.*libOSMesa"):
        rmod.check_rendering()


def test_headless_render_prints_nothing_on_stderr(tmp_path):
    # On a machine without a display VTK's default (X) window logs "bad X server connection"
    # before it falls back; check_rendering picks an off-screen window first, so a headless
    # `coordinon render` prints no VTK line at all (it has no progress lines of its own).
    import os
    import subprocess
    import sys

    from conftest import DATA_SMALL

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    out = tmp_path / "snap.png"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "hardpack",
            "render",
            str(DATA_SMALL / "ls_n300_s1.h5"),
            "-o",
            str(out),
            "--size",
            "64x64",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert res.stdout.strip() == f"wrote {out}" and out.stat().st_size > 0


def test_image_format_follows_the_suffix(tmp_path):
    """.jpg/.jpeg are JPEG (they were PNG bytes under a .jpg name); other suffixes are refused before rendering."""
    import matplotlib.image

    for name in ("a.jpg", "b.JPEG"):
        img = rmod.render(fcc(4), tmp_path / name, window_size=(120, 100), color="radius")
        data = (tmp_path / name).read_bytes()
        assert data[:3] == b"\xff\xd8\xff"  # the JPEG start-of-image marker
        back = matplotlib.image.imread(tmp_path / name)
        assert back.shape[:2] == (100, 120)
        assert np.abs(back.astype(float) - img).mean() < 10  # lossy, but the same picture
    png = tmp_path / "c.png"
    rmod.render(fcc(4), png, window_size=(120, 100))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match=r"'.gif'.*PNG \(.png\) or JPEG \(.jpg, .jpeg\)"):
        rmod.render("/nonexistent.h5", tmp_path / "d.gif")  # refused before the file is even read
    assert not list(tmp_path.glob("d.gif*"))
