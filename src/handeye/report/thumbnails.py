"""Per-view thumbnails for the HTML report: detected corners and the corners reprojected through
the chosen calibration, for every view of the data set, kept or left out.

The reprojection is the check users trust most: the board's points predicted from the robot
pose alone, ``inv(H_i @ X) @ Y`` (see :func:`handeye.evaluation.predict_cam_target`), projected
with the intrinsics used. Green crosses: detected; red circles: reprojected. A view left out is
detected again to show what the detector saw (its reason is printed under it).
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass

import numpy as np

from handeye.evaluation import predict_cam_target

__all__ = ["ViewThumbnail", "thumbnails_html", "view_thumbnails"]

_DETECTED = (60, 200, 60)
_REPROJECTED = (40, 40, 230)


@dataclass(frozen=True)
class ViewThumbnail:
    """One view's picture.

    Attributes
    ----------
    name : str
        The image file's name.
    png : bytes
        The thumbnail.
    kept : bool
    caption : str
        PnP RMSE and the chain reprojection RMSE (pixels) of a kept view, or why it was left out.
    """

    name: str
    png: bytes
    kept: bool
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
    from handeye.vision import detect, project_points, read_image
    from handeye.vision.imageio import thumbnail_png

    vs, ds, intr = result.viewset, result.dataset, result.intrinsics
    if vs is None or ds.image_paths is None or intr is None:
        return []
    target = target_from_dataset(ds.target)
    kept = {int(i): k for k, i in enumerate(vs.kept)}
    skipped = dict(vs.skipped)
    T_pred = predict_cam_target(ds.T_base_flange, result.X, result.Y, result.setup)
    P = target.object_points()
    out = []
    for i, path in enumerate(ds.image_paths):
        gray = read_image(path)
        det = vs.detections[kept[i]] if i in kept else detect(gray, target, name=path.name)
        uv_pred = project_points(T_pred[i], P, intr.K, intr.dist)
        marks = [(uv_pred, _REPROJECTED, "circle")]
        if det.success:
            marks.append((det.uv, _DETECTED, "cross"))
        if i in kept:
            r = det.uv - uv_pred[det.ids]
            chain = float(np.sqrt(np.mean(np.sum(r**2, axis=1))))
            caption = f"PnP {vs.reproj_rmse_px[kept[i]]:.2f} px, chain {chain:.2f} px"
        else:
            caption = skipped.get(str(path), "left out")
        out.append(ViewThumbnail(path.name, thumbnail_png(gray, marks, width), i in kept, caption))
    return out


def thumbnails_html(thumbs: list[ViewThumbnail]) -> str:
    """The report section's HTML: a grid of figures, left-out views marked."""
    if not thumbs:
        return "<p>No images.</p>"
    esc = html.escape
    cells = []
    for t in thumbs:
        b64 = base64.b64encode(t.png).decode("ascii")
        style = "" if t.kept else ' style="outline:3px solid #d33"'
        status = "" if t.kept else "<b>left out</b>: "
        cells.append(
            f'<figure class=thumb{style}><img alt="{esc(t.name)}" '
            f'src="data:image/png;base64,{b64}"><figcaption>{esc(t.name)}: {status}'
            f"{esc(t.caption)}</figcaption></figure>"
        )
    return (
        "<p>Green crosses: detected corners; red circles: the board's points predicted from the "
        "robot pose through the chosen calibration and projected with the intrinsics used.</p>"
        "<div class=thumbs>" + "".join(cells) + "</div>"
    )
