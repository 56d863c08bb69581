"""Built-in files found by name: relaxation scenes, sweep files and the small shipped packings.

The repository keeps them in its top-level folders ``scenes/``, ``sweeps/`` and ``data_small/``
(one copy of each file).  A wheel carries the same three folders inside the package, as
``hardpack/_builtin/{scenes,sweeps,data_small}`` (``pyproject.toml`` maps them there), so the
relative paths between them (a scene's ``input.packing = "../data_small/ls_n1000_s1.h5"``, a sweep's
``rcp_scene = "../scenes/rcp-line.toml"``) hold in both layouts.

>>> from hardpack import builtin
>>> builtin.resolve("scene", "rcp-line").name
'rcp-line.toml'

A name is the file name without its suffix (``rcp-line``, ``smoke``, ``ls_n300_s1``).  An
existing path is always taken as it is, so ``coordinon relax my-scene.toml`` works as before.
"""

from __future__ import annotations

from pathlib import Path

#: kind -> (folder, file suffix)
KINDS = {"scene": ("scenes", ".toml"), "sweep": ("sweeps", ".toml"), "packing": ("data_small", ".h5")}

_HERE = Path(__file__).resolve().parent


def folder(kind: str) -> Path:
    """The folder of the built-in files of ``kind`` ("scene", "sweep" or "packing").

    The copy inside an installed wheel (``hardpack/_builtin/<folder>``) if there is one, else the
    repository's top-level folder (a checkout or an editable install).
    """
    try:
        sub, _ = KINDS[kind]
    except KeyError:
        raise ValueError(f"builtin kind must be one of {sorted(KINDS)}, got {kind!r}") from None
    packaged = _HERE / "_builtin" / sub
    return packaged if packaged.is_dir() else _HERE.parent / sub


def names(kind: str) -> list[str]:
    """Sorted names of the built-in files of ``kind`` (file names without the suffix)."""
    d = folder(kind)
    suffix = KINDS[kind][1]
    return sorted(p.stem for p in d.glob(f"*{suffix}")) if d.is_dir() else []


def resolve(kind: str, name_or_path) -> Path:
    """The file for ``name_or_path``: an existing path as given, else the built-in file of that name.

    Parameters
    ----------
    kind : {"scene", "sweep", "packing"}
    name_or_path : str or Path
        A path to an existing file, or a built-in name such as ``"rcp-line"`` (``"rcp-line.toml"``
        is accepted too).

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        Neither a file nor a built-in name; the message lists the built-in names.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    suffix = KINDS[kind][1]
    if path.name == str(name_or_path):  # a bare name, no folder part
        candidate = folder(kind) / (path.name if path.suffix == suffix else path.name + suffix)
        if candidate.is_file():
            return candidate
    available = ", ".join(names(kind)) or "none"
    raise FileNotFoundError(
        f"{name_or_path}: no such {kind} file and no built-in {kind} of that name "
        f"(built-in {kind}s: {available}; `coordinon scenes` lists them)"
    )


def summary(path) -> str:
    """A one-line description of a built-in file: the first comment line of a TOML file, or for a
    packing N, φ and its generator command where the file records them."""
    path = Path(path)
    if path.suffix == ".toml":
        words = []
        for line in path.read_text(encoding="utf-8").splitlines():
            line = line.strip()
            if not line.startswith("#"):
                break
            words.append(line.lstrip("# ").strip())
        text = " ".join(words)
        end = text.find(". ")  # the first sentence of the leading comment block
        return text[: end + 1] if end >= 0 else text
    from .io import read

    p = read(path)
    return f"N = {p.n}, phi = {p.packing_fraction:.4f}"
