"""Hand-eye calibration proper: the frame-explicit API and everything it owns.

- :mod:`.api`: :func:`calibrate` and :func:`calibrate_all` (validated inputs, every branch:
  plain, robust, unknown scale, bootstrap); :mod:`.result`: :class:`CalibrationResult`;
- :mod:`.solve`: the closed forms on validated poses, the constant transform's per-view
  estimates and :func:`closing_spread` (what the pipeline's stages and the folds call);
- :mod:`.moments`: the all-pairs moments path (captures too large to form every motion);
  :mod:`.leave_one_out`: every leave-one-view-out fold at O(N) each;
- :mod:`.robust_fit`: RANSAC / LMedS over view triples against each view's own noise;
  :mod:`.view_noise`: that noise model, its maximum-likelihood scales and the suspect flags;
- :mod:`.checks`: the checks of a result; :mod:`.plausibility`: whether X can be the setup's;
- :mod:`.uncertainty`: X's covariance, sigmas and 95 % bounds; :mod:`.bootstrap`: the one
  bootstrap driver over views;
- :mod:`.evaluation`: held-out prediction errors, closing spread, reprojection residuals.
"""

from handeye.calibration.api import calibrate, calibrate_all
from handeye.calibration.checks import result_checks
from handeye.calibration.leave_one_out import FoldResult, calibrate_leave_one_out
from handeye.calibration.moments import STREAM_MOTIONS
from handeye.calibration.result import CalibrationResult
from handeye.calibration.solve import closing_spread, constant_transform_estimates

__all__ = [
    "STREAM_MOTIONS",
    "CalibrationResult",
    "FoldResult",
    "calibrate",
    "calibrate_all",
    "calibrate_leave_one_out",
    "closing_spread",
    "constant_transform_estimates",
    "result_checks",
]
