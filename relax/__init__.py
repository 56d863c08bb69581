"""relax: frictional soft-sphere (Hertz–Mindlin + Coulomb) relaxation driven by scene files.

Public API
----------
Scene
    A validated scene (``Scene.from_toml(path)``).
run
    ``run(scene, packing=None, *, mu=None, checkpoint=None, resume=False, progress=True,
    threads=None) -> Packing`` (``threads``: see docs/relax.md, "Threads"; any number gives the
    same bits).
Material
    Grain material (glass-bead defaults).
SceneError
    Raised for invalid scene files (names file, line, key and the allowed values).
"""

from .material import Material
from .scene import Scene, SceneError


def run(scene, packing=None, **kwargs):
    """Relax a packing under a scene; see :func:`relax.driver.run`."""
    from .driver import run as _run
    return _run(scene, packing, **kwargs)


__all__ = ["Scene", "SceneError", "Material", "run"]
