"""A recording's ImageAnnotations, decoded from the file alone with Foxglove's schemas
(mcap_ros2, not camservo), drawn over the recorded image by annotations_page.html in
headless chromium: the screenshot's pixels show the box on its corners, the heading arrow
where the Detection2D's theta points, the text, and the path open (a LINE_STRIP).

Screenshots go to test-artifacts/io/.
"""

from __future__ import annotations

import base64
import itertools
import json
import math
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from camservo.io import annotations as ann
from camservo.io.recording import Recorder
from camservo.io.recording_format import IMAGE_TOPIC
from camservo.types import Box, Frame, RobotPose

PAGE = Path(__file__).with_name("annotations_page.html")
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "io"
W, H, GREY = 320, 240, 128
BOX = Box(80.0, 70.0, 240.0, 190.0)
PATH_PX = [(20.0, 30.0), (60.0, 20.0), (60.0, 50.0)]  # open: nothing from (60, 50) back
TOL = 40  # per channel, for antialiased line pixels
ARROW_SLACK_PX = 6  # samples this near the arrow are the arrow's, not the box's or image's


def record_one_frame(path: Path, phi_rad: float) -> None:
    """A session recording of one uniform grey frame and its pose, with a path."""
    image = np.full((H, W, 3), GREY, np.uint8)
    (cu, cv) = BOX.centre_px
    pose = RobotPose(cu, cv, phi_rad, BOX, 0.0, 0.9, 0.75)
    with Recorder(path, clock_s=lambda: 0.0, path_px=PATH_PX) as rec:
        rec.write_frame(Frame(image, 0.0, 0))
        rec.write_detection(0.0, BOX, 0.9, pose=pose)


def read_back(bag: Path) -> tuple[dict, str]:
    """The first message of each topic, decoded by mcap_ros2 from the schemas the MCAP
    carries, and the ImageAnnotations schema text."""
    (mcap,) = bag.glob("*.mcap")
    first, schema_text = {}, ""
    with mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _, msg in reader.iter_decoded_messages():
            first.setdefault(channel.topic, msg)
            if channel.topic == ann.ANNOTATIONS_TOPIC:
                schema_text = schema.data.decode()
    return first, schema_text


def points_constants(schema_text: str) -> dict[str, int]:
    """PointsAnnotation's type constants, as the schema in the file declares them."""
    section = schema_text.split("MSG: foxglove_msgs/PointsAnnotation", 1)[1].split("=====")[0]
    return {k: int(v) for k, v in re.findall(r"^uint8 ([A-Z_]+)=(\d+)", section, re.M)}


def _colour(c) -> dict:
    return {"r": c.r, "g": c.g, "b": c.b, "a": c.a}


def _xy(p) -> dict:
    return {"x": p.x, "y": p.y}


def as_json(msg) -> str:
    """A decoded ImageAnnotations as the page takes it."""
    return json.dumps(
        {
            "circles": [
                {
                    "position": _xy(c.position),
                    "diameter": c.diameter,
                    "thickness": c.thickness,
                    "fill_color": _colour(c.fill_color),
                    "outline_color": _colour(c.outline_color),
                }
                for c in msg.circles
            ],
            "points": [
                {
                    "type": p.type,
                    "points": [_xy(q) for q in p.points],
                    "outline_color": _colour(p.outline_color),
                    "outline_colors": [_colour(c) for c in p.outline_colors],
                    "fill_color": _colour(p.fill_color),
                    "thickness": p.thickness,
                }
                for p in msg.points
            ],
            "texts": [
                {
                    "position": _xy(t.position),
                    "text": t.text,
                    "font_size": t.font_size,
                    "text_color": _colour(t.text_color),
                    "background_color": _colour(t.background_color),
                }
                for t in msg.texts
            ],
        }
    )


def shown_rgb(c) -> np.ndarray:
    """The colour c (0..1, with alpha) drawn over the grey image."""
    rgb = np.array([c.r, c.g, c.b]) * 255.0
    return c.a * rgb + (1.0 - c.a) * GREY


def near(img, u, v, rgb, tol=TOL, r=1) -> bool:
    """Whether a pixel within r of (u, v) has colour rgb (each channel within tol)."""
    x, y = math.floor(u), math.floor(v)
    patch = img[max(y - r, 0) : y + r + 1, max(x - r, 0) : x + r + 1].astype(float)
    return bool((np.abs(patch - rgb).max(axis=2) <= tol).any())


def segment_distance(p, a, b) -> float:
    p, a, b = (np.asarray(q, float) for q in (p, a, b))
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def along(a, b, fractions) -> list[tuple[float, float]]:
    return [(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])) for f in fractions]


def draw_and_screenshot(chromium, image_jpeg: bytes, annotations_json: str, name: str):
    context = chromium.new_context(viewport={"width": 640, "height": 480}, device_scale_factor=1)
    try:
        page = context.new_page()
        errors, urls = [], []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: urls.append(r.url))
        page.goto(PAGE.as_uri())
        url = "data:image/jpeg;base64," + base64.b64encode(image_jpeg).decode()
        page.evaluate("([u, a]) => window.draw(u, a)", [url, annotations_json])
        page.wait_for_function("document.body.dataset.drawn === '1'", timeout=5000)
        types = page.evaluate("window.POINTS_TYPES")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        png = page.locator("#view").screenshot(path=str(ARTIFACTS / f"{name}.png"))
    finally:
        context.close()
    assert errors == []
    assert all(u.startswith(("file:", "data:")) for u in urls), urls  # self-contained
    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(np.int16), types


@pytest.mark.parametrize("phi_deg", [30, 300])
def test_the_page_draws_the_decoded_annotations_over_the_image(tmp_path, chromium, phi_deg):
    record_one_frame(tmp_path / "rec", math.radians(phi_deg))
    first, schema_text = read_back(tmp_path / "rec")
    msg = first[ann.ANNOTATIONS_TOPIC]
    kinds = points_constants(schema_text)
    img, page_types = draw_and_screenshot(
        chromium, bytes(first[IMAGE_TOPIC].data), as_json(msg), f"annotations_page_{phi_deg}"
    )
    assert page_types == kinds  # the page's numbers are the schema's
    assert img.shape == (H, W, 3)
    order = [kinds["LINE_STRIP"], kinds["LINE_LOOP"], kinds["LINE_LIST"]]  # path, box, arrow
    assert [p.type for p in msg.points] == order
    path, box, arrow = msg.points
    corners = [(q.x, q.y) for q in box.points]
    assert len(corners) == 4
    shaft = [(q.x, q.y) for q in arrow.points]
    arrow_segments = list(zip(shaft[0::2], shaft[1::2], strict=True))

    def by_arrow(p, slack=ARROW_SLACK_PX):
        return any(segment_distance(p, a, b) < slack for a, b in arrow_segments)

    # The box: its colour on each of the 4 edges (the closing one too), corner to corner.
    box_rgb = shown_rgb(box.outline_color)
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        samples = [p for p in along(a, b, np.linspace(0.05, 0.95, 13)) if not by_arrow(p)]
        assert len(samples) >= 8
        missing = [p for p in samples if not near(img, *p, box_rgb)]
        assert missing == [], f"edge {a}->{b}: no box colour at {missing}"
    # ... and only there: every box-coloured pixel is within 2 px of the outline.
    ys, xs = np.nonzero(np.abs(img - box_rgb).max(axis=2) <= TOL)
    u1, v1 = corners[0]
    u2, v2 = corners[2]
    to_outline = np.minimum.reduce(
        [np.abs(xs + 0.5 - u1), np.abs(xs + 0.5 - u2), np.abs(ys + 0.5 - v1), np.abs(ys + 0.5 - v2)]
    )
    assert len(xs) > 400 and to_outline.max() <= 2.0
    # Inside the box, away from the arrow: the image itself (no fill, no box colour).
    inside = [
        (u, v)
        for u in np.arange(u1 + 6, u2 - 5, 5.0)
        for v in np.arange(v1 + 6, v2 - 5, 5.0)
        if not by_arrow((u, v))
    ]
    assert len(inside) > 400
    not_grey = [(u, v) for u, v in inside if np.abs(img[int(v), int(u)] - GREY).max() > 6]
    assert not_grey == []

    # The arrow: its colour along the shaft and both barbs.
    arrow_rgb = shown_rgb(arrow.outline_color)
    for a, b in arrow_segments:
        off = [p for p in along(a, b, np.linspace(0.1, 0.9, 9)) if not near(img, *p, arrow_rgb)]
        assert off == [], f"arrow segment {a}->{b}: no arrow colour at {off}"
    # Its pixels lie the way the Detection2D's theta points (v down on screen), out to the tip.
    theta = first[ann.DETECTIONS_TOPIC].detections[0].bbox.center.theta
    assert theta == pytest.approx(math.radians(phi_deg))
    direction = np.array([math.cos(theta), -math.sin(theta)])
    centre = np.array(BOX.centre_px)
    ys, xs = np.nonzero(np.abs(img - arrow_rgb).max(axis=2) <= TOL)
    rel = np.stack([xs + 0.5, ys + 0.5], axis=1) - centre
    ahead = rel @ direction
    assert len(xs) > 100 and ahead.min() > -3.0  # nothing of it behind the centre
    length = float(np.linalg.norm(np.array(shaft[1]) - centre))
    assert length == pytest.approx(ann.ARROW_OF_BOX * BOX.width_px)
    assert length - 3.0 < ahead.max() < length + 2.0
    mean = rel.mean(axis=0)
    seen_deg = math.degrees(math.atan2(-mean[1], mean[0])) % 360.0
    assert abs((seen_deg - phi_deg + 180.0) % 360.0 - 180.0) < 3.0

    # The text: its colour on a darkened band left-aligned at its position, nowhere else.
    (text,) = msg.texts
    assert text.text == f"{phi_deg} deg, conf 0.75"
    tx, ty, size = text.position.x, text.position.y, text.font_size
    white = np.abs(img - shown_rgb(text.text_color)).max(axis=2) <= TOL
    rows = slice(int(ty - size), math.ceil(ty + 0.4 * size))  # with the descenders (g, comma)
    band = (rows, slice(int(tx), int(tx + len(text.text) * size)))
    assert white[band].sum() > 30 and white.sum() == white[band].sum()
    first_letters = img[int(ty - size * 0.6) : int(ty), int(tx) : int(tx + 3 * size)]
    assert (first_letters.max(axis=2) < GREY - 40).mean() > 0.4  # its background

    # The path: an open LINE_STRIP, drawn along its segments and not back to its start.
    path_rgb = shown_rgb(path.outline_color)
    pts = [(q.x, q.y) for q in path.points]
    assert pts == PATH_PX
    for a, b in itertools.pairwise(pts):
        assert all(near(img, *p, path_rgb) for p in along(a, b, np.linspace(0.1, 0.9, 9)))
    closing = along(pts[-1], pts[0], np.linspace(0.2, 0.8, 7))
    assert not any(near(img, *p, path_rgb) for p in closing)
