"""Per-view thumbnails for the HTML report: detected corners and the corners reprojected through
the chosen calibration, for every view of the data set, kept or left out.

The reprojection is the check users trust most: the board's points predicted from the robot
pose alone, ``inv(H_i @ X) @ Y`` (see :func:`handeye.calibration.evaluation.predict_cam_target`),
projected with the intrinsics used. Green crosses: detected; red circles: reprojected. A view left
out shows what the detector saw in it (its reason is printed under it).

No image is read or detected again: the pictures are the previews and the detections detection
kept in the view set (:attr:`handeye.vision.ViewSet.previews` and ``found``); only a view set
built without them has its images read (and its left-out views detected) here.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass

from handeye.calibration.evaluation import predict_cam_target
from handeye.report.names import skipped_views, view_anchor

__all__ = ["ViewThumbnail", "thumbnails_html", "view_thumbnails"]

_DETECTED = (60, 200, 60)
_REPROJECTED = (40, 40, 230)


@dataclass(frozen=True)
class ViewThumbnail:
    """One view's picture.

    Attributes
    ----------
    name : str
        The view's name in the data set (usually its image file's name).
    jpeg : bytes
        The thumbnail, a JPEG file's content.
    status : {"used", "suspect", "left out"}
        Calibrated on, calibrated on but disagreeing with the others, or not calibrated on.
    caption : str
        PnP RMSE and the chain reprojection RMSE (pixels) of a calibrated view, or why it was
        left out.
    """

    name: str
    jpeg: bytes
    status: str
    caption: str


def view_thumbnails(result, width: int = 320) -> list[ViewThumbnail]:
    """A thumbnail per image of ``result.dataset`` (none for a pose-only data set).

    Parameters
    ----------
    result : PipelineResult
        A ``handeye calibrate`` result with images (``result.viewset`` set).
    width : int
        Thumbnail width, pixels.
    """
    from handeye.pipeline.detection import target_from_dataset
    from handeye.vision import project_points

    vs, ds, intr = result.viewset, result.dataset, result.intrinsics
    if vs is None or ds.image_paths is None or intr is None:
        return []
    target = target_from_dataset(ds.target)
    detected = {int(i): k for k, i in enumerate(vs.kept)}
    used = {v.name: v for v in result.views}
    skipped = dict(skipped_views(result))
    T_pred = predict_cam_target(ds.T_base_flange, result.X, result.Y, result.setup)
    P = target.object_points()
    out = []
    for i, (path, name) in enumerate(zip(ds.image_paths, ds.view_names, strict=True)):
        kept = vs.detections[detected[i]] if i in detected else None
        uv_pred = project_points(T_pred[i], P, intr.K, intr.dist)
        marks = [(uv_pred, _REPROJECTED, "circle")]
        jpeg = _picture(vs, i, path, name, target, kept, marks, width)
        v = used.get(name)
        if v is not None and v.chain_rmse_px is not None:
            status = "used" if v.suspect is None else "suspect"
            caption = f"PnP {v.pnp_rmse_px:.2f} px, chain {v.chain_rmse_px:.2f} px"
        else:
            status, caption = "left out", skipped.get(name, "left out")
        out.append(ViewThumbnail(name, jpeg, status, caption))
    return out


def _picture(vs, i, path, name, target, kept, marks, width: int) -> bytes:
    """The JPEG of view ``i``: drawn on its preview with the detection kept in ``vs``; read (and
    detected) from its file only for a view set without previews; the predicted points on grey,
    in the set's aspect ratio, for an unreadable file."""
    import numpy as np

    from handeye.vision import detect, read_image
    from handeye.vision.imageio import thumbnail_jpeg

    if not vs.previews:
        gray = read_image(path)
        det = kept if kept is not None else detect(gray, target, name=name)
        return thumbnail_jpeg(gray, _with_detected(marks, det), width)
    det = kept if kept is not None else vs.found[i]
    preview = vs.previews[i]
    if preview is None or det is None:
        w, h = vs.image_size
        blank = np.full((max(1, round(h * width / w)), width), 128, np.uint8)
        return thumbnail_jpeg(blank, marks, width, (w, h))
    return thumbnail_jpeg(preview, _with_detected(marks, det), width, det.image_size)


def _with_detected(marks, det):
    """``marks`` and the detected points' crosses when the detection succeeded."""
    return marks + [(det.uv, _DETECTED, "cross")] if det is not None and det.success else marks


_STYLE = {"used": "", "suspect": ' style="outline:3px solid #e8590c"'}
_LABEL = {"used": "", "suspect": "<b>disagrees</b>: "}


def thumbnails_html(thumbs: list[ViewThumbnail]) -> str:
    """The report section's HTML: a grid of figures, suspects and left-out views marked, each
    with the id :func:`handeye.report.names.view_anchor` gives its name."""
    if not thumbs:
        return "<p>No images.</p>"
    esc = html.escape
    cells = []
    for t in thumbs:
        b64 = base64.b64encode(t.jpeg).decode("ascii")
        style = _STYLE.get(t.status, ' style="outline:3px solid #d33"')
        status = _LABEL.get(t.status, "<b>left out</b>: ")
        cells.append(
            f'<figure class=thumb id="{view_anchor(t.name)}"{style}><img alt="{esc(t.name)}" '
            f'src="data:image/jpeg;base64,{b64}"><figcaption>{esc(t.name)}: {status}'
            f"{esc(t.caption)}</figcaption></figure>"
        )
    return (
        "<p>Green crosses: detected corners; red circles: the board's points predicted from the "
        "robot pose through the chosen calibration and projected with the intrinsics used. "
        "Orange outline: a view that disagrees with the others; red outline: left out.</p>"
        "<div class=thumbs>" + "".join(cells) + "</div>"
    )
