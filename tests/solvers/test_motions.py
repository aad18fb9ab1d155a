"""Relative motions: AX = XB holds exactly, the paper's misprint does not, pairings are right."""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import inv, make_case

from handeye import InvalidArgumentError
from handeye.solvers import motions_from_poses, pair_indices
from helpers import EXACT_TOL


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("pairs", ["all", "consecutive", "first"])
def test_ax_equals_xb_to_machine_precision(setup, pairs):
    """A_k X == X B_k on exact data, for both setups and every pairing."""
    c = make_case(3, setup, n=8)
    m = motions_from_poses(c.T_base_flange, c.T_cam_target, setup, pairs)
    assert np.abs(m.A @ c.X - c.X @ m.B).max() < 1e-12
    expected = {"all": 28, "consecutive": 7, "first": 7}[pairs]
    assert len(m) == expected == m.pairs.shape[0]


def test_paper_misprinted_b_does_not_satisfy_ax_xb():
    """The paper's printed B = Tc_i Tc_(i-1)^-1 breaks AX = XB (NOTES.md section 2)."""
    c = make_case(4, n=6)
    F, C = c.T_base_flange, c.T_cam_target
    A = inv(F[:-1]) @ F[1:]
    B_ours = C[:-1] @ inv(C[1:])
    B_paper = C[1:] @ inv(C[:-1])
    assert np.abs(A @ c.X - c.X @ B_ours).max() < 1e-12
    assert np.abs(A @ c.X - c.X @ B_paper).max() > 1e-2


def test_pair_indices():
    """Pairings enumerate the documented pairs; explicit arrays are checked."""
    np.testing.assert_array_equal(
        pair_indices(4, "all"), [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    )
    np.testing.assert_array_equal(pair_indices(4, "consecutive"), [[0, 1], [1, 2], [2, 3]])
    np.testing.assert_array_equal(pair_indices(4, "first"), [[0, 1], [0, 2], [0, 3]])
    np.testing.assert_array_equal(pair_indices(4, np.array([[3, 0]])), [[3, 0]])
    with pytest.raises(InvalidArgumentError, match="pairs: expected one of"):
        pair_indices(4, "random")
    with pytest.raises(InvalidArgumentError, match=r"pairs: indices must lie in \[0, 3\]"):
        pair_indices(4, np.array([[0, 4]]))
    with pytest.raises(InvalidArgumentError, match=r"pairs\[1\]: pairs a view with itself"):
        pair_indices(4, np.array([[0, 1], [2, 2]]))
    with pytest.raises(InvalidArgumentError, match=r"integer array of shape \(M, 2\)"):
        pair_indices(4, np.array([0.0, 1.0]))


def test_setup_is_checked():
    """An unknown setup name is refused with the known ones."""
    c = make_case(1)
    with pytest.raises(InvalidArgumentError, match="setup: expected one of"):
        motions_from_poses(c.T_base_flange, c.T_cam_target, "eye_on_hand")
    assert EXACT_TOL < 1e-8
