"""Scene files: every shipped scene parses; bad scenes fail with key, allowed values and line."""

from pathlib import Path

import pytest

from relax.scene import Scene, SceneError

ROOT = Path(__file__).resolve().parents[1]

GOOD = """\
[scene]
protocol = "rlp"

[input]
n = 100
phi = 0.3

[effects.hertz]
damping = "restitution"

[effects.friction]
mu = 0.5

[effects.pressure]
target = "10 kPa"
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", ["rcp-line.toml", "rlp-line.toml", "settle.toml"])
def test_shipped_scenes_parse(name):
    s = Scene.from_toml(ROOT / "scenes" / name)
    assert "hertz" in s.effects
    assert s.protocol in ("rcp", "rlp", "settle")
    assert repr(s).startswith("Scene.from_toml(")


def test_units_and_defaults(tmp_path):
    s = Scene.from_toml(write(tmp_path, GOOD))
    assert s.params["effects.pressure.target"] == pytest.approx(1e4)
    assert s.material.shear_modulus == pytest.approx(29e9)
    assert s.mu == 0.5 and "friction" in s.effects
    assert s.rattler_min_contacts() == 2 and s.rattler_min_contacts(0.0) == 4
    s0 = s.with_mu(0)
    assert "friction" not in s0.effects and s0.mu == 0.0
    with pytest.raises(ValueError, match="mu"):
        s.with_mu(-0.1)


@pytest.mark.parametrize("edit, key, allowed, line", [
    (("[effects.pressure]", "[effects.pressure]\nspeed = 3"), "effects.pressure.speed", "target", 15),
    (('target = "10 kPa"', 'target = "10 kHz"'), "effects.pressure.target", "kPa", 15),
    (('target = "10 kPa"', 'target = true'), "effects.pressure.target", None, 15),
    (("mu = 0.5", "mu = -1.0"), "effects.friction.mu", "[0, inf)", 12),
    (("mu = 0.5", 'mu = "high"'), "effects.friction.mu", None, 12),
    (('damping = "restitution"', 'damping = "magic"'), "effects.hertz.damping", "restitution", 9),
    (("[effects.friction]", "[effects.glue]"), "effects.glue", "friction", 11),
    (("n = 100", "n = 1.5"), "input.n", None, 5),
    (("[scene]", "[scenery]"), "scenery", "effects", 1),
])
def test_bad_scene_names_key_allowed_and_line(tmp_path, edit, key, allowed, line):
    text = GOOD.replace(*edit)
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as info:
        Scene.from_toml(path)
    msg = str(info.value)
    assert key in msg
    assert f"{path}:{line}:" in msg, msg
    if allowed:
        assert "allowed" in msg and allowed in msg, msg


def test_cross_checks(tmp_path):
    with pytest.raises(SceneError, match="pressure servo"):
        Scene.from_toml(write(tmp_path, GOOD.replace("[effects.pressure]\ntarget = \"10 kPa\"\n", "")))
    with pytest.raises(SceneError, match="input.packing"):
        Scene.from_toml(write(tmp_path, GOOD.replace('"rlp"', '"rcp"')))
    with pytest.raises(SceneError, match="never reaches static equilibrium"):
        Scene.from_toml(write(tmp_path, GOOD.replace('damping = "restitution"', 'damping = "none"')))
    with pytest.raises(SceneError, match="not valid TOML"):
        Scene.from_toml(write(tmp_path, "[scene\n"))
    with pytest.raises(FileNotFoundError):
        Scene.from_toml(tmp_path / "missing.toml")
