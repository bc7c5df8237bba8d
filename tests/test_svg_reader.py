"""Tests of gesture3d_addon.core.svg_reader.read_svg."""
import gzip
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from gesture3d_addon.core.drawing import MAX_RESAMPLED_POINTS, Drawing, polyline_length  # noqa: E402
from gesture3d_addon.core.errors import Gesture3DInputError  # noqa: E402
from gesture3d_addon.core.svg_reader import read_svg  # noqa: E402

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "svg")
NS = 'xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"'


def svg(body, attrs='viewBox="0 0 100 100"'):
    return f'<svg {NS} {attrs}>{body}</svg>'


def dense_reference(d_attr):
    """``(M, 2)`` dense samples and the length of svgpathtools' reading of ``d_attr``."""
    import svgpathtools
    ref = svgpathtools.parse_path(d_attr)
    t = np.linspace(0, 1, 40001)
    pts = np.concatenate([np.asarray(seg.point(t)) for seg in ref])
    return np.column_stack([pts.real, pts.imag]), ref.length()


# --------------------------------------------------------------------------- shapes

def test_circle_radius_and_length():
    d = read_svg(svg('<circle cx="30" cy="40" r="10"/>'))
    assert isinstance(d, Drawing) and len(d.strokes) == 1 and d.closed == [True]
    s = d.strokes[0]
    assert s.shape[1] == 2 and len(s) > 50
    r = np.hypot(s[:, 0] - 30, s[:, 1] - 40)
    assert np.allclose(r, 10, atol=2e-3)
    assert polyline_length(s, True) == pytest.approx(2 * math.pi * 10, rel=0.01)
    assert not np.allclose(s[0], s[-1])   # closed strokes do not repeat their first point


def test_ellipse_points_on_ellipse():
    d = read_svg(svg('<ellipse cx="50" cy="50" rx="40" ry="10"/>'))
    s = d.strokes[0]
    q = ((s[:, 0] - 50) / 40) ** 2 + ((s[:, 1] - 50) / 10) ** 2
    assert np.allclose(q, 1, atol=2e-3) and d.closed == [True]
    assert s[:, 0].min() == pytest.approx(10, abs=0.01) and s[:, 0].max() == pytest.approx(90, abs=0.01)


def test_rect_plain_and_rounded():
    d = read_svg(svg('<rect x="10" y="20" width="30" height="40"/>'))
    s = d.strokes[0]
    assert d.closed == [True]
    assert polyline_length(s, True) == pytest.approx(140, rel=1e-2)   # corners cut by < step
    lo, hi = d.bbox()
    assert np.allclose(lo, [10, 20]) and np.allclose(hi, [40, 60])
    d = read_svg(svg('<rect x="0" y="0" width="40" height="20" rx="5"/>'))
    expected = 2 * (40 - 10) + 2 * (20 - 10) + 2 * math.pi * 5
    assert d.total_length() == pytest.approx(expected, rel=5e-3)
    # rx larger than half the width is clamped: a 20x20 rect with rx=100 is a circle r=10
    d = read_svg(svg('<rect x="0" y="0" width="20" height="20" rx="100"/>'))
    r = np.hypot(d.strokes[0][:, 0] - 10, d.strokes[0][:, 1] - 10)
    assert np.allclose(r, 10, atol=2e-3)


def test_line_polyline_polygon():
    d = read_svg(svg('<line x1="0" y1="0" x2="30" y2="40"/>'
                     '<polyline points="0,0 10,0 10,10"/><polygon points="50 50 60 50 60 60"/>'))
    assert len(d.strokes) == 3 and d.closed == [False, False, True]
    assert np.allclose(d.strokes[0][0], [0, 0]) and np.allclose(d.strokes[0][-1], [30, 40])
    assert polyline_length(d.strokes[0]) == pytest.approx(50)
    # uniform resampling cuts corners by at most a step (0.5 % of the diagonal here)
    assert polyline_length(d.strokes[1]) == pytest.approx(20, rel=2e-2)
    assert polyline_length(d.strokes[2], True) == pytest.approx(20 + math.sqrt(200), rel=2e-2)


@pytest.mark.parametrize("d_attr", [
    "M10 10 h 20 v 20 H 10 Z",
    "M 0 0 C 10 -20 30 20 40 0 S 70 -20 80 0",
    "m0 0 c10-20 30 20 40 0 s30-20 40 0",
    "M0 0 Q 10 20 20 0 T 40 0 t 20 0",
    "M0 0 q10 20 20 0 t20 0 T 60 0",
    "M0 0 A 20 10 30 0 1 40 0 a 10 10 0 1 0 20 0",
    "M0,0 A20,10,30,1,0,40,0",
    "M0 0a5 5 0 1110 0",                 # run-together arc flags
    "M 0 0 L 10 5 20 0 l 10 5 10 -5",    # implicit repeats
    "M 5 5 10 10 20 5",                  # implicit lineto after moveto
    "M 0 0 A 3 3 0 0 1 100 0",           # radii too small: scaled up
    "M1e1 1E1 L.5.5 -1-1",               # compact number syntax
])
def test_path_matches_svgpathtools(d_attr):
    pytest.importorskip("svgpathtools")
    from scipy.spatial import cKDTree
    d = read_svg(svg(f'<path d="{d_attr}"/>', ""), step=0.05)
    ref_xy, ref_length = dense_reference(d_attr)
    gap, _ = cKDTree(ref_xy).query(d.points)
    assert gap.max() < 1e-2
    assert d.total_length() == pytest.approx(ref_length, rel=5e-3)


def test_subpaths_give_strokes_with_closed_flags():
    d = read_svg(svg('<path d="M0 0 L10 0 L10 10 Z M20 0 L30 0 m5 5 l5 0 z l 0 5"/>'))
    assert d.closed == [True, False, True, False]
    # after 'z' the current point is the subpath start (35, 5): the next 'l' starts there
    assert np.allclose(d.strokes[3][0], [35, 5]) and np.allclose(d.strokes[3][-1], [35, 10])
    assert np.allclose(d.strokes[2][0], [35, 5])


def test_relative_moveto_after_close():
    d = read_svg(svg('<path d="m10 10 l10 0 0 10 z m 5 5 h 3"/>'))
    assert np.allclose(d.strokes[1][0], [15, 15]) and np.allclose(d.strokes[1][-1], [18, 15])


# --------------------------------------------------------------------------- transforms

def test_nested_translate_rotate_scale():
    doc = svg('<g transform="translate(100,50)"><g transform="rotate(90)">'
              '<line x1="1" y1="0" x2="2" y2="0" transform="scale(2)"/></g></g>')
    s = read_svg(doc).strokes[0]
    # (1,0) -scale-> (2,0) -rotate 90-> (0,2) -translate-> (100,52)
    assert np.allclose(s[0], [100, 52], atol=1e-9) and np.allclose(s[-1], [100, 54], atol=1e-9)


def test_transform_list_matrix_rotate_centre_skew():
    doc = svg('<line x1="0" y1="0" x2="10" y2="0" transform="matrix(2 0 0 3 5 7)"/>'
              '<line x1="20" y1="10" x2="30" y2="10" transform="rotate(180, 10, 10)"/>'
              '<line x1="0" y1="10" x2="1" y2="10" transform="skewX(45)"/>'
              '<line x1="10" y1="0" x2="10" y2="1" transform="skewY(45)"/>'
              '<line x1="1" y1="1" x2="2" y2="1" transform="translate(10) scale(2),translate(0 5)"/>')
    s = read_svg(doc).strokes
    assert np.allclose(s[0][[0, -1]], [[5, 7], [25, 7]])
    assert np.allclose(s[1][[0, -1]], [[0, 10], [-10, 10]], atol=1e-9)
    assert np.allclose(s[2][[0, -1]], [[10, 10], [11, 10]], atol=1e-9)
    assert np.allclose(s[3][[0, -1]], [[10, 10], [10, 11]], atol=1e-9)
    assert np.allclose(s[4][[0, -1]], [[12, 12], [14, 12]], atol=1e-9)


def test_transform_matches_svgpathtools_parse_transform():
    parser = pytest.importorskip("svgpathtools.parser")
    text = "translate(3,-4) rotate(33 5 6) skewX(10) scale(1.5 0.5) matrix(1 .2 -.3 1 4 5) skewY(-7)"
    m = parser.parse_transform(text, strict=True)
    s = read_svg(svg(f'<line x1="1" y1="2" x2="3" y2="5" transform="{text}"/>')).strokes[0]
    expect = [(m @ [1, 2, 1])[:2], (m @ [3, 5, 1])[:2]]
    assert np.allclose(s[[0, -1]], expect, atol=1e-9)


def test_viewbox_with_mm_size_keeps_user_units():
    doc = svg('<circle cx="105" cy="148.5" r="50"/>',
              'width="210mm" height="297mm" viewBox="0 0 210 297"')
    lo, hi = read_svg(doc).bbox()
    assert np.allclose(lo, [55, 98.5], atol=1e-2) and np.allclose(hi, [155, 198.5], atol=1e-2)


def test_non_namespaced_and_lengths_with_units():
    d = read_svg('<svg><g><line x1="0" y1="0" x2="1in" y2="0"/></g></svg>')
    assert np.allclose(d.strokes[0][-1], [96, 0])


def test_nested_svg_viewport():
    doc = svg('<svg x="10" y="20" width="50" height="50" viewBox="0 0 10 10">'
              '<line x1="0" y1="0" x2="10" y2="10"/></svg>')
    s = read_svg(doc).strokes[0]
    assert np.allclose(s[[0, -1]], [[10, 20], [60, 70]])


def test_use_of_defs_element():
    doc = svg('<defs><line id="a" x1="0" y1="0" x2="10" y2="0"/></defs>'
              '<use xlink:href="#a" x="5" y="5"/><use href="#a" transform="translate(0 20)"/>')
    d = read_svg(doc)
    assert len(d.strokes) == 2
    assert np.allclose(d.strokes[0][[0, -1]], [[5, 5], [15, 5]])
    assert np.allclose(d.strokes[1][[0, -1]], [[0, 20], [10, 20]])


def test_use_of_symbol():
    doc = svg('<symbol id="s"><circle cx="0" cy="0" r="5"/></symbol><use href="#s" x="50" y="50"/>')
    s = read_svg(doc).strokes[0]
    assert np.allclose(np.hypot(s[:, 0] - 50, s[:, 1] - 50), 5, atol=1e-3)


# --------------------------------------------------------------------------- step

def test_uniform_step_given():
    d = read_svg(svg('<line x1="0" y1="0" x2="100" y2="0"/><circle cx="50" cy="50" r="20"/>'), step=1.0)
    gaps = np.linalg.norm(np.diff(d.strokes[0], axis=0), axis=1)
    assert np.allclose(gaps, 1.0) and len(d.strokes[0]) == 101
    c = d.strokes[1]
    gaps = np.linalg.norm(np.diff(np.vstack([c, c[:1]]), axis=0), axis=1)
    assert np.allclose(gaps, 1.0, rtol=0.01)


def test_default_step_is_half_percent_of_diagonal():
    d = read_svg(svg('<polyline points="0,0 30,0 30,40"/>'))
    diag = 50.0
    gaps = np.linalg.norm(np.diff(d.strokes[0], axis=0), axis=1)
    inner = gaps[np.abs(d.strokes[0][1:, 0] - 30) > 1]    # away from the corner
    assert np.allclose(inner, 0.005 * diag, rtol=0.02)


def test_huge_polyline_and_path_are_bounded():
    n = 100_000
    xs = np.arange(n) * 0.01
    ys = (np.arange(n) % 7).astype(float)
    pts = " ".join(f"{x:.2f},{y:.0f}" for x, y in zip(xs, ys))
    d = read_svg(f'<svg {NS}><polyline points="{pts}"/></svg>')
    assert len(d.strokes) == 1 and 1000 < len(d.points) <= MAX_RESAMPLED_POINTS + 2
    lo, hi = d.bbox()
    assert np.allclose(lo, [0, 0]) and np.allclose(hi, [xs[-1], 6])
    path = "M0 0 " + " ".join(f"L{x:.2f} {y:.0f}" for x, y in zip(xs[1:], ys[1:]))
    d2 = read_svg(f'<svg {NS}><path d="{path}"/></svg>')
    assert len(d2.points) == len(d.points)
    assert d2.total_length() == pytest.approx(d.total_length(), rel=1e-6)


def test_many_curves():
    path = "M0 0 " + " ".join("c 1 -1 2 1 3 0 s 2 1 3 0" for _ in range(20_000))
    d = read_svg(svg(f'<path d="{path}"/>', ""))
    assert len(d.points) <= MAX_RESAMPLED_POINTS + 2 and np.isfinite(d.points).all()


# --------------------------------------------------------------------------- visibility

def test_hidden_and_non_rendered_elements_are_ignored():
    visible = '<line x1="0" y1="0" x2="10" y2="0"/>'
    hidden = [
        '<line x1="0" y1="50" x2="90" y2="90" display="none"/>',
        '<line x1="0" y1="50" x2="90" y2="90" style="fill:none; display : none"/>',
        '<g style="display:none"><circle cx="50" cy="50" r="40"/></g>',
        '<g visibility="hidden"><circle cx="50" cy="50" r="40"/></g>',
        '<line x1="0" y1="50" x2="90" y2="90" style="visibility:hidden"/>',
        '<defs><circle cx="50" cy="50" r="40"/></defs>',
        '<clipPath><rect width="90" height="90"/></clipPath>',
        '<mask><rect width="90" height="90"/></mask>',
        '<symbol><rect width="90" height="90"/></symbol>',
        '<marker><rect width="90" height="90"/></marker>',
        '<pattern><rect width="90" height="90"/></pattern>',
        '<metadata><rect width="90" height="90"/></metadata>',
        '<title>t</title><desc>d</desc>',
        '<text x="0" y="90">hello</text>',
        '<foo:bar xmlns:foo="urn:x"><rect width="90" height="90"/></foo:bar>',
    ]
    for h in hidden:
        d = read_svg(svg(visible + h))
        assert len(d.strokes) == 1, h
        assert np.allclose(d.bbox()[1], [10, 0]), h


def test_visible_child_of_hidden_group_is_drawn():
    d = read_svg(svg('<g visibility="hidden"><line x1="0" y1="0" x2="10" y2="0"/>'
                     '<line x1="0" y1="5" x2="10" y2="5" visibility="visible"/></g>'))
    assert len(d.strokes) == 1 and np.allclose(d.strokes[0][0], [0, 5])


def test_filled_shape_without_stroke_is_kept_and_degenerate_skipped():
    d = read_svg(svg('<rect width="10" height="10" fill="red" stroke="none"/>'
                     '<line x1="5" y1="5" x2="5" y2="5"/><circle r="0"/><rect width="0" height="5"/>'
                     '<polyline points="1 1"/><path d="M 3 3 Z"/><path d=""/>'))
    assert len(d.strokes) == 1 and d.closed == [True]


def test_huge_arc_radius_is_fine():
    d = read_svg(svg('<path d="M0 0 A 1e300 1e300 0 0 1 10 0 A 1e-300 1e-300 0 0 1 20 0 '
                     'A 5 5 0 0 1 30 0 A 5 5 0 0 1 30 0"/>'))
    # huge radius: a straight line; tiny radius: scaled up to a half circle (SVG F.6.6);
    # coincident endpoints: no arc
    assert np.isfinite(d.points).all()
    assert d.total_length() == pytest.approx(10 + 10 * math.pi, rel=5e-3)  # corners cut


def test_file_path_and_source(tmp_path):
    p = tmp_path / "pose.svg"
    p.write_text(svg('<circle cx="5" cy="5" r="4"/>'), encoding="utf-8")
    for src in (str(p), p):
        d = read_svg(src)
        assert d.source == str(p) and len(d.strokes) == 1
    assert len(read_svg(p.read_bytes()).strokes) == 1
    z = tmp_path / "pose.svgz"
    z.write_bytes(gzip.compress(p.read_bytes()))
    assert len(read_svg(z).strokes) == 1


def test_fixture_inkscape_like_file():
    d = read_svg(os.path.join(DATA, "inkscape_like.svg"))
    # the visible layer: one closed body path, two limbs; the hidden layer is ignored
    assert d.closed == [True, False, False]
    lo, hi = d.bbox()
    assert np.all(lo >= 0) and np.all(hi <= [210, 297])


# --------------------------------------------------------------------------- errors

def raises(source, *words, step=None):
    with pytest.raises(Gesture3DInputError) as info:
        read_svg(source, step=step)
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w.lower() in msg.lower(), msg
    return msg


def test_error_missing_file(tmp_path):
    raises(str(tmp_path / "nope.svg"), "nope.svg", "does not exist")
    raises(tmp_path, "directory")


def test_error_not_utf8(tmp_path):
    p = tmp_path / "latin.svg"
    p.write_bytes(b'<svg><text>\xe9\xff</text></svg>')
    raises(str(p), "latin.svg", "utf-8")


def test_error_malformed_xml(tmp_path):
    p = tmp_path / "bad.svg"
    p.write_text('<svg>\n<g>\n<path d="M0 0 L1 1">\n</svg>', encoding="utf-8")
    raises(str(p), "bad.svg", "not well-formed", "line 4", "column")


def test_error_root_not_svg():
    raises("<html><body/></html>", "root element", "<html>")


def test_error_root_viewbox_of_no_size():
    body = '<path d="M10 10 L90 90"/>'
    raises(svg(body, 'viewBox="0 0 0 100"'), "viewBox '0 0 0 100'", "zero width or height",
           "remove it")
    raises(svg(body, 'viewBox="0 0 100 -5"'), "negative width or height")
    # a nested viewBox of no size hides its own content only; an unreadable root one is
    # ignored, as renderers do
    d = read_svg(svg(body + '<svg width="10" height="10" viewBox="0 0 0 0">'
                            '<path d="M0 0 L5 5"/></svg>'))
    assert len(d.strokes) == 1
    assert len(read_svg(svg(body, 'viewBox="0 0 abc 100"')).strokes) == 1


def test_error_no_visible_strokes():
    msg = raises(svg('<defs><circle r="5"/></defs><text>hi</text>'), "no visible strokes")
    assert "export the drawing's strokes as SVG paths" in msg
    raises(svg(""), "no visible strokes")


@pytest.mark.parametrize("body,words", [
    ('<path d="M0 0 L 10 nan"/>', ["path", "line 1", "'n'"]),
    ('<path d="M0 0 L 10"/>', ["needs 2 numbers"]),
    ('<path d="L 10 10"/>', ["moveto"]),
    ('<path d="M0 0 L 1e999 5"/>', ["too large"]),
    ('<path d="M0 0 Z 5 5"/>', ["closepath"]),
    ('<path d="M0 0 A 5 5 0 2 1 10 0"/>', ["arc flag"]),
    ('<circle cx="5" cy="5" r="abc"/>', ["circle", "length"]),
    ('<polyline points="0 0 1 1 2"/>', ["odd number"]),
    ('<polyline points="0 0 1 inf"/>', ["not a number"]),
    ('<line x1="0" y1="0" x2="10" y2="0" transform="rotate(1 2)"/>', ["transform", "rotate"]),
    ('<line x1="0" y1="0" x2="10" y2="0" transform="spin(3)"/>', ["transform"]),
    ('<line x1="0" y1="0" x2="1e300" y2="0" transform="scale(1e300)"/>', ["exceed"]),
])
def test_error_bad_numbers(body, words):
    raises(svg(body), *words)


def test_error_entity_declaration():
    bomb = ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><svg>&b;</svg>')
    raises(bomb, "entit", "plain svg")


def test_external_doctype_is_fine():
    doc = ('<?xml version="1.0" encoding="ISO-8859-1"?>\n<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" '
           '"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">\n' + svg('<circle r="3"/>'))
    assert len(read_svg(doc).strokes) == 1


def test_error_circular_use():
    raises(svg('<g id="g"><line x2="5"/><use href="#g"/></g>'), "circular")


def test_error_use_bomb_is_bounded():
    levels = ['<line id="l0" x1="0" y1="0" x2="1" y2="0"/>']
    for k in range(1, 9):
        levels.append(f'<g id="l{k}">' + f'<use href="#l{k - 1}"/>' * 10 + '</g>')
    raises(svg("<defs>" + "".join(levels) + '</defs><use href="#l8"/>'), "more than")


def test_error_bad_step_and_source_type():
    raises(svg('<circle r="3"/>'), "step", step=0)
    raises(svg('<circle r="3"/>'), "step", step=float("nan"))
    raises(12345, "int")


def test_error_deep_nesting():
    raises(svg("<g>" * 1000 + '<line x2="5"/>' + "</g>" * 1000), "nested")
