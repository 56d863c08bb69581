"""Numba compilation flags, in one place for every kernel of the project.

Every ``@njit`` kernel in hardpack, relax and compare takes its options from
here so that caching and floating-point semantics are uniform:

- ``cache=True``: compiled machine code is stored next to the module
  (``__pycache__``) and reused by later processes, so only the first run on a
  machine pays the compile time.
- ``error_model="numpy"``: division by zero gives inf/nan instead of raising,
  which removes a branch from every division in hot loops.  Kernels that can
  divide by zero check their inputs before they are called.
- ``fastmath`` is *off* in ``JIT``: event-driven and contact kernels need IEEE
  semantics for ``inf`` (meaning "no event") and exact comparisons near
  contact.  ``JIT_FAST`` allows only fused multiply-add (``"contract"``) and
  approximate reciprocals (``"arcp"``) -- never ``nnan``/``ninf`` -- for
  arithmetic kernels where those rewrites are harmless.
- ``JIT_HELPER`` is ``JIT`` without numba's reference counting, for small
  helpers that take arrays, never allocate, and are called from hot loops
  (the LS kernel's cell and neighbour-list updates).  A numba function
  increments and decrements the reference count of every array argument on
  entry and exit, with atomic instructions and a call each; in the LS kernel
  that was 7 % of the time at N = 10^4.  A helper compiled with this option
  that tried to allocate would fail to compile, not misbehave.
"""

JIT = dict(cache=True, nogil=True, error_model="numpy")
JIT_FAST = dict(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
JIT_HELPER = dict(JIT, _nrt=False)
