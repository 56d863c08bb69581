"""hardpack.builtin: scenes, sweep files and shipped packings found by name; ``coordinon scenes``."""

from pathlib import Path

import pytest

from hardpack import builtin
from hardpack.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "kind, folder, suffix",
    [("scene", "scenes", ".toml"), ("sweep", "sweeps", ".toml"), ("packing", "data_small", ".h5")],
)
def test_names_are_the_repository_files(kind, folder, suffix):
    # in a checkout (editable install) the built-in folders are the repository's own: one copy of each file
    assert builtin.folder(kind) == ROOT / folder
    files = sorted(p.stem for p in (ROOT / folder).glob(f"*{suffix}"))
    assert files and builtin.names(kind) == files


def test_resolve_name_path_and_suffix(tmp_path, monkeypatch):
    assert builtin.resolve("scene", "rcp-line") == ROOT / "scenes" / "rcp-line.toml"
    assert builtin.resolve("scene", "rcp-line.toml") == ROOT / "scenes" / "rcp-line.toml"
    assert builtin.resolve("packing", "ls_n300_s1") == ROOT / "data_small" / "ls_n300_s1.h5"
    # an existing file wins over a built-in of the same name
    own = tmp_path / "rcp-line.toml"
    own.write_text("# mine\n")
    monkeypatch.chdir(tmp_path)
    assert builtin.resolve("scene", "rcp-line.toml") == Path("rcp-line.toml")


def test_unknown_name_lists_the_builtins():
    with pytest.raises(FileNotFoundError, match=r"no built-in scene of that name.*rcp-line, rlp-line"):
        builtin.resolve("scene", "rcp-lien")
    # a path with a folder part is never taken for a name
    with pytest.raises(FileNotFoundError, match="no such sweep file"):
        builtin.resolve("sweep", "elsewhere/smoke.toml")
    with pytest.raises(ValueError, match="builtin kind"):
        builtin.folder("scenes")


def test_scene_and_sweep_load_by_name():
    from compare.sweep import load_sweep
    from relax.scene import Scene

    scene = Scene.from_toml("rcp-line")
    assert scene.name == "rcp-line"
    # the scene's relative input path resolves beside the built-in folder
    assert Path(scene.input_packing) == (ROOT / "data_small" / "ls_n1000_s1.h5").resolve()
    assert load_sweep("smoke").name == "smoke"


def test_scenes_command_lists_every_builtin(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for kind in builtin.KINDS:
        for name in builtin.names(kind):
            line = next(ln for ln in out.splitlines() if ln.split()[:1] == [name])
            assert len(line.split()) > 1, f"{name}: no description"
    assert "RCP line" in out and "N = 300, phi = 0.6399" in out
