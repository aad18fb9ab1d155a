"""Hand-eye objectives: vectorised values equal a per-candidate reference loop to 1e-12."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.geometry.se3 import exp_se3, invert
from handeye.refine.objectives import (
    GeodesicObjective,
    PaperObjective,
    make_objective,
    transform_from_vector,
    vector_from_transform,
)
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses

VEC_TOL = 1e-12


def _capture(seed, noise=None, n=19):
    rng = np.random.default_rng(seed)
    return simulate_capture(random_camera_poses(n, rng), rng, noise=noise)


def _candidates(X_true, n, seed, spread=0.02):
    rng = np.random.default_rng(seed)
    xi = rng.normal(0, spread, (n, 6))
    return X_true @ exp_se3(xi)


def _reference(A, B, X, variant="norm"):
    """Straightforward e1, e2 of one candidate, paper eq. (7)-(8)."""
    s1 = s2 = 0.0
    for Ak, Bk in zip(A, B, strict=True):
        Ah = X @ Bk @ invert(X)
        s1 += np.sum((Ak[:3, :3] - Ah[:3, :3]) ** 2)
        d = Ak[:3, 3] - Ah[:3, 3]
        if variant == "norm":
            s2 += (np.linalg.norm(d) / np.linalg.norm(Ak[:3, 3])) ** 2
        else:
            s2 += np.sum((d / Ak[:3, 3]) ** 2)
    return np.sqrt(s1 / len(A)), np.sqrt(s2 / len(A))


def _reference_geodesic(A, B, X, w):
    a2 = t2 = 0.0
    for Ak, Bk in zip(A, B, strict=True):
        Ah = X @ Bk @ invert(X)
        E = Ak[:3, :3].T @ Ah[:3, :3]
        a2 += np.arccos(np.clip((np.trace(E) - 1) / 2, -1, 1)) ** 2
        t2 += np.sum((Ak[:3, 3] - Ah[:3, 3]) ** 2)
    return np.sqrt(a2 / len(A)) + w * np.sqrt(t2 / len(A))


@pytest.fixture(scope="module")
def setting():
    cap = _capture(0)
    return cap, _candidates(cap.X_true, 40, 1)


@pytest.mark.parametrize("pairs", ["consecutive", "all"])
@pytest.mark.parametrize("form", ["moments", "direct"])
def test_paper_norm_matches_reference(setting, pairs, form):
    """e1 and e2 (norm ratio) of (P, 7) and (P, 4, 4) populations equal the reference loop."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs=pairs)
    obj = PaperObjective(m, form=form)
    ref = np.array([_reference(m.A, m.B, X) for X in T])
    for cand in (T, vector_from_transform(T)):
        e1, e2 = obj.terms(cand)
        assert e1.shape == e2.shape == (len(T),)
        np.testing.assert_allclose(e1, ref[:, 0], rtol=0, atol=VEC_TOL)
        np.testing.assert_allclose(e2, ref[:, 1], rtol=0, atol=VEC_TOL)
        np.testing.assert_allclose(obj(cand), ref.sum(1), rtol=0, atol=VEC_TOL)
    np.testing.assert_array_equal(obj.e1(T), obj.terms(T)[0])
    np.testing.assert_array_equal(obj.e2(T), obj.terms(T)[1])


def test_paper_elementwise_matches_reference(setting):
    """The element-wise e2 variant equals its reference loop."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    obj = make_objective("paper-elementwise", m)
    ref = np.array([_reference(m.A, m.B, X, "elementwise") for X in T])
    np.testing.assert_allclose(obj.e2(vector_from_transform(T)), ref[:, 1], rtol=1e-12, atol=0)
    np.testing.assert_allclose(obj.e1(T), ref[:, 0], rtol=0, atol=VEC_TOL)


@pytest.mark.parametrize("pairs", ["consecutive", "all"])
def test_geodesic_matches_reference(setting, pairs):
    """The geodesic cost equals its reference loop; the weight is the residual RMS ratio at
    the reference solution."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs=pairs)
    obj = GeodesicObjective(m, X_ref=T[0])
    ang, trans = obj.rms_parts(T[:1])
    np.testing.assert_allclose(obj.weight * trans, ang, rtol=1e-12)
    ref = np.array([_reference_geodesic(m.A, m.B, X, obj.weight) for X in T])
    np.testing.assert_allclose(obj(vector_from_transform(T)), ref, rtol=0, atol=VEC_TOL)
    fixed = GeodesicObjective(m, weight=2.0)
    assert fixed.weight == 2.0


def test_exact_data_zero_at_truth():
    """On noise-free data every cost vanishes at X_true and is positive away from it."""
    cap = _capture(3, NoiseModel(0.0, 0.0, 0.0, 0.0))
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    T = np.concatenate([cap.X_true[None], _candidates(cap.X_true, 5, 2)])
    direct = PaperObjective(m, form="direct")(T)
    assert direct[0] < 1e-13 and np.all(direct[1:] > 1e-3)
    # The moment form loses precision to cancellation near an exact fit (documented): 1e-7.
    assert PaperObjective(m)(vector_from_transform(T))[0] < 1e-7
    geo = GeodesicObjective(m, weight=1.0)(T)
    assert geo[0] < 1e-13 and np.all(geo[1:] > 1e-3)


def test_quaternion_normalised_and_sign_fixed_inside(setting):
    """Scaling a candidate's quaternion by any non-zero factor, negative too, changes nothing."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    x = vector_from_transform(T)
    y = x.copy()
    y[:, :4] *= np.linspace(-3.0, 2.0, len(x))[:, None] + 0.01
    for obj in (PaperObjective(m), PaperObjective(m, form="direct"), GeodesicObjective(m, 1.0)):
        np.testing.assert_allclose(obj(y), obj(x), rtol=0, atol=VEC_TOL)
    np.testing.assert_allclose(transform_from_vector(y), T, atol=1e-14)


def test_residuals_sum_to_squared_terms(setting):
    """The least-squares residuals square-sum to e1^2 + e2^2 (paper) and to
    RMS(theta)^2 + w^2 RMS(dp)^2 (geodesic)."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    for variant in ("norm", "elementwise"):
        obj = PaperObjective(m, variant)
        e1, e2 = obj.terms(T[:1])
        r = obj.residuals(T[0])
        assert r.shape == (12 * len(m),)
        np.testing.assert_allclose(r @ r, e1[0] ** 2 + e2[0] ** 2, rtol=1e-12)
    geo = GeodesicObjective(m, weight=3.0)
    ang, trans = geo.rms_parts(T[:1])
    r = geo.residuals(T[0])
    np.testing.assert_allclose(r @ r, ang[0] ** 2 + 9.0 * trans[0] ** 2, rtol=1e-10)


def test_population_shapes(setting):
    """Populations of 1 and many candidates give (P,) values; bad shapes raise."""
    cap, T = setting
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    obj = PaperObjective(m)
    assert obj(T[:1]).shape == (1,)
    big = np.repeat(vector_from_transform(T), 10, axis=0)
    assert obj(big).shape == (400,)
    with pytest.raises(ValueError, match=r"expected candidates of shape \(P, 7\) or \(P, 4, 4\)"):
        obj(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="e2_variant: expected one of"):
        PaperObjective(m, "ratio")
    with pytest.raises(ValueError, match="objective: expected one of"):
        make_objective("l2", m)
    with pytest.raises(ValueError, match="give either weight or X_ref"):
        GeodesicObjective(m)


def test_vector_round_trip(setting):
    """transform -> [q, t] -> transform is the identity, quaternions canonical (w >= 0)."""
    _, T = setting
    x = vector_from_transform(T)
    assert np.all(x[:, 0] >= 0)
    np.testing.assert_allclose(transform_from_vector(x), T, atol=1e-14)
