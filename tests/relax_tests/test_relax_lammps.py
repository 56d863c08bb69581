"""relax against LAMMPS on one binary collision: the same Hertz + Tsuji law gives the same rebound.

LAMMPS comes from the test extra (PyPI ``lammps[mpi]``).  Two glass beads (the default
material: G = 29 GPa, ν = 0.2, R = 50 μm, ρ = 2500 kg/m³) meet head-on; the measured
restitution (rebound over approach speed) of relax's ``tsuji`` damping must equal that of
LAMMPS ``pair_style granular`` with ``hertz/material E e ν ... damping tsuji limit_damping``
(relax, too, clamps the total normal force at zero).  A constant-factor difference in the
damping prefactor (e.g. √(m* k_n) instead of √(m* F_n/δ), a factor √1.5 in η) moves the
measured restitution by 3–25 % at these e, far outside the tolerance.
"""

import numpy as np
import pytest
from conftest import lammps_run
from numpy.testing import assert_allclose
from relax_helpers import MAT, binary_restitution


def lammps_restitution(e_in, tmp_path, v=0.1):
    R = MAT.radius
    E = 2 * MAT.shear_modulus * (1 + MAT.poisson_ratio)
    L = 40 * R
    commands = [
        "units si",
        "atom_style sphere",
        "boundary p p p",
        "comm_modify vel yes",
        f"region b block 0 {L} 0 {L} 0 {L}",
        "create_box 1 b",
        f"create_atoms 1 single {L / 2} {L / 2} {L / 2 - 1.0001 * R}",
        f"create_atoms 1 single {L / 2} {L / 2} {L / 2 + 1.0001 * R}",
        f"set type 1 diameter {2 * R}",
        f"set type 1 density {MAT.density}",
        f"set atom 1 vx 0 vy 0 vz {v / 2}",
        f"set atom 2 vx 0 vy 0 vz {-v / 2}",
        "pair_style granular",
        f"pair_coeff * * hertz/material {E} {e_in} {MAT.poisson_ratio} "
        "tangential linear_nohistory 1.0 0.0 damping tsuji limit_damping",
        "neighbor 1e-5 bin",
        "fix 1 all nve/sphere",
        "timestep 1e-9",
        "run 20000",
    ]  # contact time ≈ 0.5 μs: 500 steps; the run lasts 20 μs
    got = lammps_run(commands, ["v", "id"], tmp_path)  # in a child process (conftest.lammps_run)
    vz = got["v"][np.argsort(got["id"]), 2]
    return (vz[1] - vz[0]) / v


@pytest.mark.parametrize("e_in", [0.3, 0.8])
def test_tsuji_damping_matches_lammps(e_in, tmp_path):
    ours = binary_restitution("tsuji", e_in, 1e-3)
    theirs = lammps_restitution(e_in, tmp_path)
    # both codes resolve the contact with hundreds of steps; the speed and time-step
    # dependence of the measured restitution is below 0.6 % here (1e-3 vs 1e-2 reduced speed)
    assert_allclose(ours, theirs, rtol=5e-3)
    assert 0.0 < ours < 1.0
