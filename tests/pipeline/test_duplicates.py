"""The duplicate-view check: the sorted sweep finds exactly the pairs a comparison of every pair
finds, on captures with duplicates, near misses and views that share one pose."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.pipeline.checks import (
    DUPLICATE_ROT_RAD,
    DUPLICATE_TRANS_M,
    _duplicate_pairs,
    check_duplicates,
)
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def _brute(F: np.ndarray, C: np.ndarray) -> set[tuple[int, int]]:
    """Every pair compared: the definition the sweep must reproduce."""

    def same(T, U):
        dt = np.linalg.norm(T[:3, 3] - U[:3, 3])
        dr = np.linalg.norm(T[:3, :3] - U[:3, :3]) / np.sqrt(2.0)
        return dt <= DUPLICATE_TRANS_M and dr <= DUPLICATE_ROT_RAD

    n = len(F)
    return {
        (i, j) for i in range(n) for j in range(i + 1, n) if same(F[i], F[j]) and same(C[i], C[j])
    }


def _nudged(T: np.ndarray, rng: np.random.Generator, size: float) -> np.ndarray:
    """T moved by about ``size`` tolerances in translation and rotation."""
    U = T.copy()
    U[:3, 3] += rng.normal(size=3) * size * DUPLICATE_TRANS_M / np.sqrt(3)
    U[:3, :3] = U[:3, :3] @ matrix_from_rotvec(
        rng.normal(size=3) * size * DUPLICATE_ROT_RAD / np.sqrt(3)
    )
    return U


@pytest.mark.parametrize("seed", range(6))
def test_the_sweep_finds_the_pairs_every_comparison_finds(seed):
    rng = np.random.default_rng(seed)
    cap = simulate_capture(random_camera_poses(40, rng), rng, "eye_in_hand", NoiseModel())
    F, C = list(cap.T_base_flange), list(cap.T_cam_target)
    for _ in range(25):  # copies within, near and beyond the tolerances, of either table
        k = int(rng.integers(len(F)))
        size = float(rng.choice([0.0, 0.5, 0.9, 1.1, 3.0]))
        F.append(_nudged(F[k], rng, size))
        C.append(_nudged(C[k], rng, size) if rng.random() < 0.8 else _nudged(C[k], rng, 5.0))
    # Views sharing the robot pose exactly (a camera turned about a fixed flange position).
    F.append(F[3].copy())
    C.append(_nudged(C[3], rng, 50.0))
    F, C = np.array(F), np.array(C)
    got = {tuple(sorted(map(int, p))) for p in _duplicate_pairs(F, C)}
    brute = _brute(F, C)
    # True duplicates only, linking the same views as every comparison does.
    assert got <= brute and _components(got) == _components(brute)
    assert got  # the copies of size 0 are always there


def _components(pairs: set[tuple[int, int]]) -> set[frozenset[int]]:
    """The groups of views the pairs link (connected components)."""
    groups: dict[int, set[int]] = {}
    for i, j in pairs:
        merged = groups.get(i, {i}) | groups.get(j, {j})
        for k in merged:
            groups[k] = merged
    return {frozenset(g) for g in groups.values()}


def test_equal_rows_give_one_pair_per_copy():
    """20 000 copies of one view (a hostile or broken file) give 19 999 pairs, each copy with
    the first, not the 2e8 pairs of every comparison; the message counts and bounds them."""
    rng = np.random.default_rng(2)
    cap = simulate_capture(random_camera_poses(2, rng), rng, "eye_in_hand", NoiseModel())
    F = np.concatenate([np.tile(cap.T_base_flange[:1], (20000, 1, 1)), cap.T_base_flange[1:]])
    C = np.concatenate([np.tile(cap.T_cam_target[:1], (20000, 1, 1)), cap.T_cam_target[1:]])
    pairs = _duplicate_pairs(F, C)
    assert len(pairs) == 19999 and set(pairs[:, 0].tolist()) == {0}
    names = [f"v{i}" for i in range(len(F))]
    with pytest.raises(DatasetError, match=r"^19999 duplicated view\(s\): 'v0' = 'v1' = ") as e:
        check_duplicates(F, C, names)
    assert len(str(e.value)) < 400


def test_groups_and_message_name_each_duplicate_once():
    rng = np.random.default_rng(1)
    cap = simulate_capture(random_camera_poses(3, rng), rng, "eye_in_hand", NoiseModel())
    F, C = np.tile(cap.T_base_flange, (3, 1, 1)), np.tile(cap.T_cam_target, (3, 1, 1))
    names = [f"v{i}" for i in range(9)]
    with pytest.raises(DatasetError, match=r"^6 duplicated view\(s\): 'v0' = 'v3' = 'v6'; "):
        check_duplicates(F, C, names)
    check_duplicates(cap.T_base_flange, cap.T_cam_target, names[:3])  # none: no error
