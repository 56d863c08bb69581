"""Scene files: every shipped scene parses; bad scenes fail with key, allowed values and line."""

from pathlib import Path

import pytest

from relax.scene import Scene, SceneError

ROOT = Path(__file__).resolve().parents[2]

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


@pytest.mark.parametrize(
    "edit, key, allowed, line",
    [
        (("[effects.pressure]", "[effects.pressure]\nspeed = 3"), "effects.pressure.speed", "target", 15),
        (('target = "10 kPa"', 'target = "10 kHz"'), "effects.pressure.target", "kPa", 15),
        (('target = "10 kPa"', "target = true"), "effects.pressure.target", None, 15),
        (("mu = 0.5", "mu = -1.0"), "effects.friction.mu", "[0, inf)", 12),
        (("mu = 0.5", 'mu = "high"'), "effects.friction.mu", None, 12),
        (('damping = "restitution"', 'damping = "magic"'), "effects.hertz.damping", "restitution", 9),
        (("[effects.friction]", "[effects.glue]"), "effects.glue", "friction", 11),
        (("n = 100", "n = 1.5"), "input.n", None, 5),
        (("[scene]", "[scenery]"), "scenery", "effects", 1),
    ],
)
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
        Scene.from_toml(write(tmp_path, GOOD.replace('[effects.pressure]\ntarget = "10 kPa"\n', "")))
    with pytest.raises(SceneError, match="input.packing"):
        Scene.from_toml(write(tmp_path, GOOD.replace('"rlp"', '"rcp"')))
    with pytest.raises(SceneError, match="never reaches static equilibrium"):
        Scene.from_toml(write(tmp_path, GOOD.replace('damping = "restitution"', 'damping = "none"')))
    with pytest.raises(SceneError, match="not valid TOML"):
        Scene.from_toml(write(tmp_path, "[scene\n"))
    with pytest.raises(FileNotFoundError):
        Scene.from_toml(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    "material, key, fix",
    [
        ("shear_modulus = 29", "material.shear_modulus", "shear_modulus = '29 GPa'"),
        ("radius = 50", "material.radius", "radius = '50 um'"),
        ("density = 2.5", "material.density", "density = '2500 kg/m^3'"),
        ("shear_modulus = -29", "material.shear_modulus", None),
        ("radius = 0", "material.radius", None),
    ],
)
def test_material_values_carry_file_and_line(tmp_path, material, key, fix):
    """A bare number far outside granular materials (29 = 29 Pa) is refused with the fix; a value
    that is not > 0 too; both with file:line like every other scene error."""
    p = write(tmp_path, GOOD.replace("[effects.hertz]", f"[material]\n{material}\n\n[effects.hertz]"))
    lines = p.read_text().splitlines()
    line = next(k for k, s in enumerate(lines, 1) if s.startswith(material.split()[0] + " "))
    with pytest.raises(SceneError) as info:
        Scene.from_toml(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}:{line}: {key}:"), msg
    if fix:
        assert fix in msg and "far outside" in msg


def test_material_with_a_unit_outside_the_range_is_warned_about(tmp_path):
    from relax.scene import SceneWarning

    p = write(tmp_path, GOOD.replace("[effects.hertz]", '[material]\nshear_modulus = "29 Pa"\n\n[effects.hertz]'))
    with pytest.warns(SceneWarning, match=r"s\.toml:\d+: material.shear_modulus: 29 Pa is far outside"):
        s = Scene.from_toml(p)
    assert s.material.shear_modulus == 29.0


def test_binary_scene_file_is_refused_clearly(tmp_path):
    p = tmp_path / "b.toml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(SceneError, match=r"b\.toml: not a scene file: byte \d+ is not UTF-8"):
        Scene.from_toml(p)
