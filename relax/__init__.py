"""relax: frictional soft-sphere (Hertz–Mindlin + Coulomb) relaxation driven by scene files.

Public API
----------
Scene
    A validated scene (``Scene.from_toml(path)``).
run
    ``run(scene, packing=None, *, mu=None, checkpoint=None, resume=False, progress=True,
    max_steps=None, source=None, threads=None, trace=None, max_wall_time=None) -> Packing``:
    the one-call form (``threads``: see docs/relax.md, "Threads"; any number gives the same bits).
init, advance, to_packing
    The same in three steps, the driver shape of the LS generator
    (``hardpack.generator.init / run / to_packing``)::

        state = relax.init(scene, packing, mu=0.1)      # -> RelaxState, step 0
        relax.load_checkpoint(state, "x.ckpt.h5")       # optional: continue a checkpoint
        relax.advance(state, checkpoint="x.ckpt.h5")    # to a stop criterion -> stop reason
        packing = relax.to_packing(state)

RelaxState, load_checkpoint
    The state of one relaxation (:mod:`relax.state`); resuming from a checkpoint.
Material
    Grain material (glass-bead defaults).
SceneError
    Raised for invalid scene files (names file, line, key and the allowed values).

The driver (and with it numba) is imported on first use of these names, so that ``import relax``
stays light for the ``coordinon`` command's plug-in.
"""

from .material import Material
from .scene import Scene, SceneError

#: Names served from relax.driver on first use (module __getattr__, PEP 562).
_DRIVER = ("run", "init", "advance", "to_packing", "load_checkpoint", "RelaxState")

__all__ = ["Scene", "SceneError", "Material", *_DRIVER]


def __getattr__(name):
    if name in _DRIVER:
        from . import driver

        return getattr(driver, name)
    raise AttributeError(f"module 'relax' has no attribute {name!r}")
