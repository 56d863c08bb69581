import h5py
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import hardpack
from hardpack import FormatError, Packing


def _packing(rng, n=20):
    return Packing(
        rng.uniform(0, 3, (n, 3)),
        rng.uniform(0.1, 0.2, n),
        [3.0, 3.0, 4.0],
        velocities=rng.normal(size=(n, 3)),
        info={
            "seed": 7,
            "stop_reason": "pressure",
            "reduced_pressure": 1e12,
            "params": {"growth_rate": 0.01},
            "pressure_history": rng.uniform(size=(5, 4)),
        },
        particle_data={"rattler": rng.uniform(size=n) < 0.1},
    )


def test_round_trip_is_bit_exact(tmp_path, rng):
    p = _packing(rng)
    p.set_contacts({"i": [0, 1], "j": [2, 3], "fn": rng.normal(size=(2, 3))}, {"mu": 0.1, "force_unit": "N"})
    path = tmp_path / "p.h5"
    p.write(path)
    q = hardpack.read(path)
    assert_array_equal(q.positions, p.positions)
    assert_array_equal(q.radii, p.radii)
    assert_array_equal(q.box, p.box)
    assert_array_equal(q.velocities, p.velocities)
    assert_array_equal(q.particle_data["rattler"], p.particle_data["rattler"])
    assert_array_equal(q.contacts["fn"], p.contacts["fn"])
    assert q.contacts_attrs == {"mu": 0.1, "force_unit": "N"}
    assert q.info["seed"] == 7 and q.info["params"] == {"growth_rate": 0.01}
    assert_array_equal(q.info["pressure_history"], p.info["pressure_history"])


def test_layout_matches_the_documented_v1(tmp_path, rng):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path) as f:
        assert f.attrs["format"] == "coordinon.packing"
        assert int(f.attrs["format_version"]) == 1
        assert f["particles/position"].shape == (20, 3) and f["particles/position"].dtype == np.float64
        assert f["particles/radius"].shape == (20,)
        assert_array_equal(f["box"].attrs["lengths"], [3.0, 3.0, 4.0])


def test_reader_ignores_groups_added_by_later_stages(tmp_path, rng):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        f.create_group("future_stage").create_dataset("x", data=np.arange(3))
    assert hardpack.read(path).n == 20


def test_other_format_and_version_rejected(tmp_path, rng):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = 2
    with pytest.raises(FormatError, match="format_version 2 is not supported"):
        hardpack.read(path)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something.else"
    with pytest.raises(FormatError, match="not a coordinon packing file"):
        hardpack.read(other)
    text = tmp_path / "text.h5"
    text.write_text("hello")
    with pytest.raises(FormatError, match="not an HDF5 file"):
        hardpack.read(text)


@pytest.mark.parametrize("value", ["one", "1", 1.5, True])
def test_non_integer_format_version_names_file_and_attribute(tmp_path, rng, value):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = value
    with pytest.raises(FormatError, match=rf"{path}: root attribute format_version=.* is not an integer"):
        hardpack.read(path)
    with h5py.File(path, "a") as f:
        del f.attrs["format_version"]
    with pytest.raises(FormatError, match=rf"{path}: root attribute format_version is missing"):
        hardpack.read(path)


@pytest.mark.parametrize("text", ["{bad json", "[1, 2]", b"\xff\xfe"])
def test_damaged_provenance_json_names_file_and_field(tmp_path, rng, text):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        f["provenance"].attrs["json"] = np.void(text) if isinstance(text, bytes) else text
    with pytest.raises(FormatError, match=rf"{path}: /provenance attribute json"):
        hardpack.read(path)


def test_a_file_without_spheres_is_refused(tmp_path, rng):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        parts = f["particles"]
        for key in list(parts):
            del parts[key]
        parts.create_dataset("position", data=np.zeros((0, 3)))
        parts.create_dataset("radius", data=np.zeros(0))
    with pytest.raises(FormatError, match=rf"{path}: /particles/position holds no spheres"):
        hardpack.read(path)


def test_invalid_particle_data_names_the_file(tmp_path, rng):
    path = tmp_path / "p.h5"
    _packing(rng).write(path)
    with h5py.File(path, "a") as f:
        f["particles/radius"][3] = np.nan
    with pytest.raises(ValueError, match=rf"{path}: radii: particle 3"):
        hardpack.read(path)


def test_failed_write_keeps_the_previous_file(tmp_path, rng):
    path = tmp_path / "p.h5"
    p = _packing(rng)
    p.write(path)
    before = path.read_bytes()
    p.info["bad"] = object()  # not serialisable: the write must fail before touching path
    with pytest.raises(TypeError, match="info"):
        p.write(path)
    assert path.read_bytes() == before
    assert [x.name for x in tmp_path.iterdir()] == ["p.h5"]  # no temporary left behind


def test_unknown_suffix_is_an_error(tmp_path, rng):
    with pytest.raises(ValueError, match="unknown suffix '.foo'"):
        _packing(rng).write(tmp_path / "p.foo")
    with pytest.raises(ValueError, match="unknown suffix"):
        hardpack.read(tmp_path / "p.foo")


def test_error_inside_the_write_leaves_no_partial_file(tmp_path, rng):
    p = _packing(rng)
    p.particle_data["position"] = np.zeros(20)  # reserved name: fails half-way through the HDF5 write
    with pytest.raises(ValueError, match="reserved"):
        p.write(tmp_path / "p.h5")
    assert list(tmp_path.iterdir()) == []


def test_written_files_have_ordinary_permissions(tmp_path, rng):
    import os

    umask = os.umask(0o022)
    try:
        _packing(rng).write(tmp_path / "p.h5")
    finally:
        os.umask(umask)
    assert (tmp_path / "p.h5").stat().st_mode & 0o777 == 0o644
