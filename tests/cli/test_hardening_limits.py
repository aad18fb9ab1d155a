"""Resource limits on hostile input (issue 24): pixel bombs refused from the header before any
decoder runs, one YAML parser for every YAML the package reads, a limit on the number of views,
and error messages that stay short whatever they list."""

from __future__ import annotations

import re
import struct
import time
import zlib
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from test_hardening import FAST, _capture, _fail, _native, _no_partial
from test_hardening import _image_set as _image_dataset

import handeye
import handeye.vision.image_batch as image_batch
from handeye.cli.main import MAX_MESSAGE_CHARS, main
from handeye.errors import (
    DatasetError,
    DetectionError,
    HandEyeError,
    ResourceLimitError,
    listing,
)
from handeye.geometry import make_transform, matrix_from_rotvec
from handeye.io.image_header import image_size
from handeye.io.ros_images import image_array, message_image, write_image_message
from handeye.limits import MAX_IMAGE_PIXELS, MAX_VIEWS, raised_limits
from handeye.pipeline.checks import check_duplicates
from handeye.vision import Chessboard, read_image
from handeye.vision.image_batch import detect_images
from handeye.vision.imageio import decode_image
from helpers import png_bytes

SRC = Path(__file__).resolve().parents[2] / "src" / "handeye"
TARGET = "{type: chessboard, rows: 9, cols: 11, square_m: 0.0202}"
BOMB_SIDE = 20000
# The message of a pixel bomb: the image, its size, the limit, how to raise it.
BOMB_MESSAGE = (
    rf"20000 x 20000 = 400000000 pixels, more than the limit of {MAX_IMAGE_PIXELS} pixels per "
    r"image; if the image is genuine, raise the limit with --max-image-pixels N"
)


def _chunk(kind: bytes, data: bytes) -> bytes:
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))


@pytest.fixture(scope="module")
def png_bomb() -> bytes:
    """A genuine 20000 x 20000 grey PNG (all black): 1.7 MB that decode to 400 MB."""
    z = zlib.compressobj(1)
    rows = bytes(BOMB_SIDE + 1) * 500
    idat = b"".join(z.compress(rows) for _ in range(BOMB_SIDE // 500)) + z.flush()
    ihdr = struct.pack(">IIBBBBB", BOMB_SIDE, BOMB_SIDE, 8, 0, 0, 0, 0)
    sig = b"\x89PNG\r\n\x1a\n"
    return sig + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


@pytest.fixture
def no_decoding(monkeypatch):
    """OpenCV's decoders fail the test if called."""

    def refuse(*args, **kwargs):
        raise AssertionError("an image was decoded")

    monkeypatch.setattr(cv2, "imread", refuse)
    monkeypatch.setattr(cv2, "imdecode", refuse)


#: The images' target: a 9 x 11 chessboard of 20.2 mm squares.
CHESSBOARD = {"type": "chessboard", "rows": 9, "cols": 11, "square_m": 0.0202}


def _image_set(root: Path, images: list[bytes]) -> tuple[Path, dict[Path, bytes]]:
    """A native data set of ``images`` (bytes of PNG files) with a chessboard target; returns
    its folder and the image files with their bytes."""
    root = _image_dataset(root, images, CHESSBOARD)
    return root, {p: p.read_bytes() for p in (root / "images").iterdir()}


def _unchanged(files: dict[Path, bytes]) -> None:
    for p, data in files.items():
        assert p.read_bytes() == data, p


# ------------------------------------------------------------------ 1. pixels


def test_png_bombs_are_refused_from_the_header(tmp_path, capsys, png_bomb, no_decoding) -> None:
    """Three 20000 x 20000 PNGs: handeye calibrate refuses the first from its header, before any
    decoder runs, naming the image, its size, the limit and the option; nothing written, the
    images untouched."""
    root, files = _image_set(tmp_path / "d", [png_bomb] * 3)
    out = tmp_path / "o"
    t0 = time.perf_counter()
    err = _fail(
        capsys, ["calibrate", str(root), "--out", str(out), *FAST], r"v0\.png: " + BOMB_MESSAGE
    )
    assert time.perf_counter() - t0 < 5.0
    assert "handeye calibrate: error:" in err
    _no_partial(tmp_path, out)
    _unchanged(files)


def test_max_image_pixels_option_and_api(tmp_path, capsys) -> None:
    """--max-image-pixels lowers (or raises) the limit for calibrate and dataset init, and
    raised_limits does the same in Python; the default lets ordinary images through."""
    root, files = _image_set(tmp_path / "d", [png_bytes(64, 48)] * 3)
    argv = ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST]
    _fail(capsys, [*argv, "--max-image-pixels", "3000"], r"v0\.png: 64 x 48 = 3072 pixels, more")
    _unchanged(files)
    image = next(iter(files))
    assert read_image(image).shape == (48, 64)
    with raised_limits(image_pixels=3000), pytest.raises(ResourceLimitError, match="3072 pixels"):
        read_image(image)
    # dataset init reads the images' headers: the same limit, nothing written
    folder = tmp_path / "init"
    (folder / "images").mkdir(parents=True)
    for k in range(3):
        (folder / "images" / f"{k}.png").write_bytes(png_bytes(64, 48))
        np.savetxt(folder / "images" / f"{k}.txt", np.eye(4))
    init = ["dataset", "init", str(folder), "--target", TARGET, "--max-image-pixels", "3000"]
    _fail(capsys, init, r"0\.png: 64 x 48 = 3072 pixels, more than the limit of 3000")
    assert not (folder / "dataset.yaml").exists() and not (folder / "poses.csv").exists()
    _fail(
        capsys, [*argv, "--max-image-pixels", "0"], r"--max-image-pixels: expected an integer >= 1"
    )


_FORMATS = [".png", ".jpg", ".bmp", ".tif", ".pgm", ".ppm", ".pbm", ".pam", ".webp", ".ras"]


@pytest.mark.parametrize("suffix", _FORMATS)
def test_header_sizes_of_every_format(tmp_path, suffix) -> None:
    """Each format OpenCV writes reads its (width, height) from the header alone, equal to the
    decoded shape; the header cut short reads None (never decoded unchecked)."""
    img = np.random.default_rng(0).integers(0, 255, (37, 53), dtype=np.uint8)
    path = tmp_path / f"a{suffix}"
    if not cv2.imwrite(str(path), img if suffix != ".ppm" else cv2.merge([img] * 3)):
        pytest.skip(f"this OpenCV does not write {suffix}")
    assert image_size(path) == (53, 37)
    assert read_image(path).shape == (37, 53)
    data = path.read_bytes()
    assert image_size(data) == (53, 37)
    assert image_size(data[:6]) is None


def test_header_sizes_of_other_layouts(tmp_path) -> None:
    """Progressive JPEG, BigTIFF-free TIFF in big-endian order, lossless WebP, PFM, Radiance
    HDR and GIF headers (hand-made where OpenCV does not write them) read their sizes."""
    img = np.zeros((21, 34, 3), np.uint8)
    _, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])
    assert image_size(jpg.tobytes()) == (34, 21)
    _, webp = cv2.imencode(".webp", img, [cv2.IMWRITE_WEBP_QUALITY, 101])  # lossless: VP8L
    assert webp.tobytes()[12:16] == b"VP8L" and image_size(webp.tobytes()) == (34, 21)
    _, hdr = cv2.imencode(".hdr", img.astype(np.float32))
    assert image_size(hdr.tobytes()) == (34, 21)
    _, pfm = cv2.imencode(".pfm", img.astype(np.float32))
    assert image_size(pfm.tobytes()) == (34, 21)
    tiff_be = b"MM\x00\x2a\x00\x00\x00\x08\x00\x02" + (
        struct.pack(">HHII", 256, 4, 1, 70000) + struct.pack(">HHIHH", 257, 3, 1, 9, 0)
    )
    assert image_size(tiff_be) == (70000, 9)
    assert image_size(b"GIF89a" + struct.pack("<HH", 640, 480) + bytes(8)) == (640, 480)
    vp8x = b"RIFF\x00\x00\x00\x00WEBPVP8X" + bytes(8) + (19999).to_bytes(3, "little") * 2
    assert image_size(vp8x) == (20000, 20000)


def test_unreadable_headers_are_never_decoded(tmp_path, no_decoding) -> None:
    """A file whose header states no size (another format, garbage) is unreadable: read_image
    and decode_image refuse it without calling OpenCV, and a batch reports it unreadable."""
    path = tmp_path / "x.jp2"
    path.write_bytes(b"\x00\x00\x00\x0cjP  \r\n\x87\n" + bytes(64))  # JPEG 2000
    with pytest.raises(DetectionError, match=r"x\.jp2: unreadable image \(not a PNG, JPEG"):
        read_image(path)
    with pytest.raises(DatasetError, match=r"blob: unreadable image \(not a PNG, JPEG"):
        decode_image(path.read_bytes(), "blob")
    (r,) = detect_images([path], Chessboard(6, 9, 0.03), jobs=1)
    assert r.detection is None and "unreadable image (not a PNG" in r.unreadable


def test_batch_refuses_a_bomb_before_decoding_any_image(tmp_path, png_bomb, monkeypatch) -> None:
    """detect_images checks every header before it decodes the first image: a bomb last in the
    list stops the batch with nothing decoded."""
    files = [tmp_path / f"{k}.png" for k in range(3)]
    for f in files[:2]:
        f.write_bytes(png_bytes(32, 24))
    files[2].write_bytes(png_bomb)
    decoded = []
    monkeypatch.setattr(image_batch.cv2, "imdecode", lambda *a: decoded.append(a))
    with pytest.raises(ResourceLimitError, match=r"2\.png: " + BOMB_MESSAGE):
        detect_images(files, Chessboard(6, 9, 0.03), jobs=1)
    assert decoded == []


def test_ros_image_messages_are_limited(tmp_path, png_bomb, no_decoding) -> None:
    """sensor_msgs Image by width * height (before its data is read) and CompressedImage by its
    data's header: refused under the same limit, and no file written."""
    raw = SimpleNamespace(encoding="mono8", width=BOMB_SIDE, height=BOMB_SIDE, step=BOMB_SIDE,
                          data=b"", is_bigendian=0)  # fmt: skip
    with pytest.raises(ResourceLimitError, match=r"/camera/image_raw: " + BOMB_MESSAGE):
        image_array(raw, "/camera/image_raw")
    compressed = SimpleNamespace(format="png", data=png_bomb)
    with pytest.raises(ResourceLimitError, match=r"/camera/compressed: " + BOMB_MESSAGE):
        message_image(compressed, "/camera/compressed")
    with pytest.raises(ResourceLimitError, match=r"/c: f0: " + BOMB_MESSAGE):
        write_image_message(compressed, tmp_path / "out" / "f0", "/c")
    with pytest.raises(ResourceLimitError, match=BOMB_MESSAGE):
        write_image_message(raw, tmp_path / "out" / "f1", "/c")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ 2. one YAML parser

_ALIAS_BOMB = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{k}: &{k} [{', '.join([f'*{p}'] * 9)}]\n"
    for p, k in zip("abcdefgh", "bcdefghi", strict=True)
)


def test_target_file_alias_bomb_is_refused(tmp_path, capsys) -> None:
    """A 700-byte alias bomb as --target FILE (dataset init, and calibrate BAG through the same
    parser) is refused at its first anchor within a second; nothing written."""
    bomb = tmp_path / "target.yaml"
    bomb.write_text(_ALIAS_BOMB)
    assert len(_ALIAS_BOMB) < 800
    folder = tmp_path / "set"
    folder.mkdir()
    (folder / "0.png").write_bytes(png_bytes(16, 12))
    np.savetxt(folder / "0.txt", np.eye(4))
    before = sorted(folder.iterdir())
    t0 = time.perf_counter()
    _fail(
        capsys,
        ["dataset", "init", str(folder), "--target", str(bomb)],
        r"target\.yaml: invalid YAML \(line 1: YAML anchors and aliases",
    )
    inline = ["dataset", "init", str(folder), "--target", _ALIAS_BOMB]
    _fail(capsys, inline, r"--target: invalid YAML \(line 1: YAML anchors and aliases")
    conv = ["dataset", "init", str(folder), "--target", TARGET, "--pose-table",
            str(folder / "0.txt"), "--convention", str(bomb)]  # fmt: skip
    _fail(capsys, conv, r"target\.yaml: invalid YAML \(line 1: YAML anchors")
    assert time.perf_counter() - t0 < 3.0
    assert sorted(folder.iterdir()) == before


def test_bag_target_alias_bomb_is_refused(tmp_path, capsys) -> None:
    """handeye calibrate BAG --target FILE: the same bomb, refused quickly, nothing written."""
    pytest.importorskip("rosbags")
    from handeye.io.bag_write import BagContent, write_bag

    bag = write_bag(tmp_path / "capture", BagContent(tf=[(0.0, "base_link", "tool0", np.eye(4))]))
    bomb = tmp_path / "target.yaml"
    bomb.write_text(_ALIAS_BOMB)
    out = tmp_path / "o"
    t0 = time.perf_counter()
    argv = ["calibrate", str(bag), "--out", str(out), "--image-topic", "/camera/image_raw",
            "--target", str(bomb), "--quiet"]  # fmt: skip
    _fail(capsys, argv, r"target\.yaml: invalid YAML \(line 1: YAML anchors and aliases")
    assert time.perf_counter() - t0 < 3.0
    _no_partial(tmp_path, out)


def test_one_yaml_parser_in_the_package() -> None:
    """No module but io/_common.py calls PyYAML's loaders: every YAML goes through parse_yaml
    (aliases refused, size limited)."""
    call = re.compile(r"\byaml\.(safe_load|load|full_load|unsafe_load|load_all|safe_load_all|"
                      r"compose|compose_all|parse|scan)\s*\(|\bLoader\s*=|"
                      r"\(\s*yaml\.\w*Loader\s*\)")  # calls, and loaders subclassed # fmt: skip
    found = [
        f"{p.relative_to(SRC)}:{n}"
        for p in sorted(SRC.rglob("*.py"))
        if p.name != "_common.py" or p.parent.name != "io"
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if call.search(line)
    ]
    assert found == [], found
    assert (
        "yaml.load(text, Loader=loader or NoAliasLoader)"
        in (SRC / "io" / "_common.py").read_text()
    )


# ------------------------------------------------------------------ 3. views


def _poses(n: int) -> tuple[np.ndarray, np.ndarray]:
    cap = _capture(n=10)
    reps = -(-n // 10)
    return np.tile(cap.T_base_flange, (reps, 1, 1))[:n], np.tile(cap.T_cam_target, (reps, 1, 1))[
        :n
    ]


def test_api_refuses_too_many_views_before_any_work() -> None:
    """10^5 views: handeye.calibrate refuses within a second, naming the count, the limit and
    how to raise it; raised_limits lets a smaller limit be raised again."""
    F, C = _poses(100_000)
    t0 = time.perf_counter()
    match = rf"T_base_flange: 100000 views, more than the limit of {MAX_VIEWS} per calibration"
    with pytest.raises(ResourceLimitError, match=match + r"; .*raised_limits\(views=N\)"):
        handeye.calibrate(F, C)
    assert time.perf_counter() - t0 < 2.0
    with raised_limits(views=9), pytest.raises(ResourceLimitError, match="10 views"):
        handeye.calibrate(F[:10], C[:10])
    assert handeye.calibrate(F[:10], C[:10]).T_flange_cam.shape == (4, 4)


def test_cli_refuses_too_many_views_before_any_work(tmp_path, capsys) -> None:
    """20,000 views from the CLI under --quiet: refused in seconds, one line with the count, the
    limit and --max-views; nothing written; --max-views lowers it."""
    F, C = _poses(20_000)
    root = _native(tmp_path / "d", F, C, names=[f"v{i}" for i in range(len(F))])
    table = (root / "poses.csv").read_bytes()
    out = tmp_path / "o"
    t0 = time.perf_counter()
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(out), "--quiet"],
        rf"case: 20000 views, more than the limit of {MAX_VIEWS} per calibration; keep fewer "
        r"\(e\.g\. --every K\), or raise the limit with --max-views N",
    )
    assert time.perf_counter() - t0 < 15.0
    _no_partial(tmp_path, out)
    assert (root / "poses.csv").read_bytes() == table
    small = _native(tmp_path / "s")
    argv = ["calibrate", str(small), "--out", str(out), *FAST, "--max-views", "9"]
    _fail(capsys, argv, r"10 views, more than the limit of 9")
    plan = ["plan", "--next", "--dataset", str(small), "--k", "2", "--max-views", "9"]
    _fail(capsys, plan, r"handeye plan: error: case: 10 views, more than the limit of 9")
    _no_partial(tmp_path, out)


# ------------------------------------------------------------------ 4. bounded messages


def test_duplicate_rows_message_is_bounded() -> None:
    """200,000 rows, each pose twice: the duplicate check's one-line message lists a few views
    and says how many more (it was 1,000,163 bytes); a group of many equal rows too."""
    rng = np.random.default_rng(0)
    n = 100_000
    F, C = (make_transform(matrix_from_rotvec(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))
            for _ in range(2))  # fmt: skip
    names = [f"row{i}" for i in range(2 * n)]
    with pytest.raises(DatasetError) as info:
        check_duplicates(np.concatenate([F, F]), np.concatenate([C, C]), names)
    message = str(info.value)
    assert len(message) < 300, len(message)
    assert message.startswith("100000 duplicated view(s): 'row0' = 'row100000'; 'row1' = ")
    assert "'row4' = 'row100004'; ... and 99995 more have the same" in message
    with pytest.raises(DatasetError, match=r"'row0' = 'row1' = 'row2' = 'row3' = 'row4' = \.\.\. "
                       r"and 195 more have"):  # fmt: skip
        check_duplicates(np.tile(F[:1], (200, 1, 1)), np.tile(C[:1], (200, 1, 1)), names[:200])


def test_listing_helper() -> None:
    """listing shows at most a few items, then '... and N more'."""
    assert listing([]) == "" and listing(["a"]) == "a"
    assert listing(range(5)) == "0, 1, 2, 3, 4"
    assert listing(range(8)) == "0, 1, 2, 3, 4, ... and 3 more"
    assert listing(iter(range(10**6)), 2, sep=" = ") == "0 = 1 = ... and 999998 more"


def test_cli_error_line_is_bounded(tmp_path, capsys, monkeypatch) -> None:
    """The CLI's last guard: an error of megabytes over many lines is printed as one line of
    at most MAX_MESSAGE_CHARS characters, its start and end kept."""
    import handeye.cli.calibrate as calibrate

    def huge(args):
        raise HandEyeError("start\n" + "x y\n" * 500_000 + "end")

    monkeypatch.setattr(calibrate, "run", huge)
    _fail(capsys, ["calibrate", str(tmp_path), "--out", str(tmp_path / "o")], r"error: start x y")
    monkeypatch.setattr(calibrate, "run", huge)
    main(["calibrate", str(tmp_path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    line = err.rstrip("\n")
    assert "\n" not in line and line.endswith("x y end")
    assert len(line) <= MAX_MESSAGE_CHARS + len("handeye calibrate: error: ")
    assert "characters left out" in line
