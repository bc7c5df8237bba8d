"""Read an SVG gesture drawing into a :class:`~.drawing.Drawing`.

Frame (CONVENTIONS §1): every returned point ``(u, v)`` is in the user units of the
**root** ``viewBox`` with all nested ``transform`` attributes applied; the root
viewBox → viewport mapping (``width``/``height``, e.g. ``"210mm"``) is *not* applied.
+u right, +v down.

Pipeline (one function per step):

1. :func:`_load_bytes`      path / bytes / text → UTF-8 bytes (size-bounded, ``.svgz`` ok)
2. :func:`_parse_xml`       bytes → element tree (expat; ``<!ENTITY>`` rejected)
3. :class:`_Collector`      tree → subpaths, each a ``(K, 4) complex`` array of cubic
   Bézier control points in root user units (lines, quadratics, arcs, circles ... are
   all converted to cubics exactly or to < 1e-6 relative error)
4. :func:`_flatten`         cubics → polylines ``(N, 2) float``, adaptively (chord error
   below a tolerance relative to the drawing size), vectorised over all segments
5. :func:`~.drawing.resample_drawing` at a uniform arc-length step.

Every problem with the input raises :class:`~.errors.Gesture3DInputError` with a one-line
message naming the file. The path-data parser is our own (not ``svgpathtools``): it is
strict about numbers (``nan``, ``inf``, stray characters are errors, not skipped), keeps
one stroke and one ``closed`` flag per subpath, treats degenerate arcs as the SVG
implementation notes say, and is fast enough for 10^5-segment paths. Only numpy is needed.
"""
from __future__ import annotations

import math
import os
import re
import zlib
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat

import numpy as np

from .drawing import Drawing, resample_drawing
from .errors import Gesture3DInputError

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"

#: Default resampling step, as a fraction of the drawing's bounding-box diagonal.
DEFAULT_STEP_FRACTION = 0.005
#: Curves are flattened so that the chord error is below this fraction of the diagonal.
FLATTEN_TOLERANCE = 2e-5
#: Bounds that keep time and memory finite for any input.
MAX_FILE_BYTES = 32 * 1024 * 1024
MAX_ATTRIBUTE_CHARS = 8 * 1024 * 1024
MAX_SEGMENTS = 500_000
MAX_ELEMENTS = 100_000
MAX_DEPTH = 200
MAX_SAMPLES_PER_CURVE = 1_000
FLATTEN_BUDGET = 1_000_000
#: Coordinates (root user units) beyond this magnitude are rejected as absurd.
MAX_COORDINATE = 1e12

_ARC_PIECE = math.pi / 6  # arcs are split into cubics of at most 30° (error ~4e-7·r)
_LINE_KEY = " line"       # pseudo-attribute holding the source line of an element

_NUMBER = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_NUMBER_RE = re.compile(_NUMBER)
_NUMBER_FULL_RE = re.compile(_NUMBER + r"\Z")
_SEPARATORS_RE = re.compile(r"[\s,]*\Z")
_PATH_TOKEN_RE = re.compile(r"[MmZzLlHhVvCcSsQqTtAa]|" + _NUMBER)
_PATH_COMMANDS = frozenset("MmZzLlHhVvCcSsQqTtAa")
_PATH_NARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7}
_LENGTH_RE = re.compile(r"\s*(" + _NUMBER + r")\s*(px|mm|cm|in|pt|pc|em|ex|%)?\s*\Z", re.I)
_UNIT_PX = {None: 1.0, "px": 1.0, "mm": 96 / 25.4, "cm": 96 / 2.54, "in": 96.0,
            "pt": 96 / 72, "pc": 16.0, "em": 16.0, "ex": 8.0}
_TRANSFORM_RE = re.compile(r"[\s,]*(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^()]*)\)")
_TRANSFORM_NARGS = {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3),
                    "skewX": (1,), "skewY": (1,)}

_CONTAINERS = frozenset({"g", "a", "switch"})
_SHAPES = frozenset({"path", "line", "polyline", "polygon", "rect", "circle", "ellipse"})
# Everything else (defs, clipPath, mask, symbol, marker, pattern, metadata, title, desc,
# text, style, image, foreignObject, gradients, filters, foreign namespaces) is not drawn.


class _PathDataError(ValueError):
    """Bad path/points data; the walker adds the element and file to the message."""


class _EntityDeclared(Exception):
    """Raised from the expat handler when the document declares an entity."""


# --------------------------------------------------------------------------- public API

def read_svg(source, step=None) -> Drawing:
    """Read an SVG drawing.

    source : str | os.PathLike | bytes
        A file path, or SVG text (``bytes``, or a ``str`` whose first non-blank
        character is ``<``). Gzip-compressed data (``.svgz``) is accepted.
    step : float > 0 or None
        Arc-length resampling step in root user units. ``None``: 0.5 % of the
        bounding-box diagonal of the drawing. The step is enlarged when the result would
        exceed :data:`~.drawing.MAX_RESAMPLED_POINTS` points.

    Returns a :class:`Drawing` whose ``strokes`` are ``(N_k, 2) float`` arrays (``N_k >= 2``)
    in root viewBox user units, one per visible subpath / shape, and ``closed[k]`` True for
    closed outlines (subpaths ending in ``Z``, polygons, rects, circles, ellipses).

    Raises :class:`Gesture3DInputError` for any unreadable, malformed, unsafe, absurd or
    empty input.
    """
    step = _check_step(step)
    data, name = _load_bytes(source)
    try:
        root = _parse_xml(data, name)
        subpaths = _Collector(root, name).collect()
        return _build_drawing(subpaths, name, step)
    except (MemoryError, RecursionError):
        raise Gesture3DInputError(
            f"The SVG {name} is too large or too deeply nested to read: simplify the "
            "drawing or export only its strokes.") from None


# --------------------------------------------------------------------------- input

def _check_step(step):
    """``step`` as a float > 0 or None; raises Gesture3DInputError otherwise."""
    if step is None:
        return None
    if isinstance(step, bool):
        raise Gesture3DInputError(f"The resampling step must be a positive number, got {step!r}.")
    try:
        value = float(step)
    except (TypeError, ValueError):
        raise Gesture3DInputError(
            f"The resampling step must be a positive number, got {step!r}.") from None
    if not (math.isfinite(value) and value > 0):
        raise Gesture3DInputError(f"The resampling step must be a positive number, got {step!r}.")
    return value


def _load_bytes(source):
    """``(data, name)``: the document as UTF-8 ``bytes`` and a name for messages."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        return _decode(bytes(source), "(SVG data)"), "(SVG data)"
    if isinstance(source, str) and source.lstrip(" \t\r\n\ufeff").startswith("<"):
        try:
            return source.lstrip("\ufeff").encode("utf-8"), "(SVG text)"
        except UnicodeEncodeError:
            raise Gesture3DInputError(
                "The SVG text contains invalid characters (unpaired surrogates): "
                "pass the text of a real SVG file.") from None
    if not isinstance(source, (str, os.PathLike)):
        raise Gesture3DInputError(
            f"Cannot read an SVG from a {type(source).__name__}: pass a file path, "
            "or the SVG text as str or bytes.")
    try:
        path = os.fspath(source)
        if isinstance(path, bytes):
            path = os.fsdecode(path)
        name = path
        if not os.path.exists(path):
            raise Gesture3DInputError(f"The SVG file {name} does not exist: check the path.")
        if os.path.isdir(path):
            raise Gesture3DInputError(f"{name} is a directory, not an SVG file: "
                                      "give the path of the .svg file.")
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except Gesture3DInputError:
        raise
    except (OSError, ValueError, TypeError) as e:
        reason = getattr(e, "strerror", None) or str(e)
        raise Gesture3DInputError(
            f"The SVG file {source!s} cannot be read ({reason}): check the path and its "
            "permissions.") from None
    if len(data) > MAX_FILE_BYTES:
        raise Gesture3DInputError(
            f"The SVG file {name} is larger than {MAX_FILE_BYTES // 2**20} MB: "
            "export only the drawing's strokes.")
    return _decode(data, name), name


def _decode(data: bytes, name: str) -> bytes:
    """Uncompress gzip data, check it decodes as UTF-8 (or UTF-16 with a BOM), return UTF-8."""
    if data[:2] == b"\x1f\x8b":
        try:
            inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
            out = inflater.decompress(data, MAX_FILE_BYTES + 1)
        except zlib.error as e:
            raise Gesture3DInputError(
                f"The SVG {name} looks gzip-compressed but is corrupt ({e}): re-export it.") from None
        if len(out) > MAX_FILE_BYTES:
            raise Gesture3DInputError(
                f"The SVG {name} uncompresses to more than {MAX_FILE_BYTES // 2**20} MB: "
                "export only the drawing's strokes.")
        data = out
    try:
        if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
            text = data.decode("utf-16")
        else:
            text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise Gesture3DInputError(
            f"The SVG {name} is not UTF-8 text (undecodable byte at offset {e.start}): "
            "save it as UTF-8 SVG.") from None
    if not text.strip():
        raise Gesture3DInputError(f"The SVG {name} is empty: export the drawing as SVG.")
    try:
        return text.encode("utf-8")
    except UnicodeEncodeError:
        raise Gesture3DInputError(
            f"The SVG {name} contains invalid characters: save it as UTF-8 SVG.") from None


def _parse_xml(data: bytes, name: str) -> ET.Element:
    """Parse UTF-8 XML bytes into an element tree.

    Tags and attribute names are ``"namespace local"`` (or ``"local"``); each element gets
    the pseudo-attribute ``" line"`` (its source line). Entity declarations are refused,
    so entity-expansion bombs cannot run; external DTDs are never loaded.
    """
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate(encoding="UTF-8", namespace_separator=" ")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)

    def start(tag, attrs):
        attrs[_LINE_KEY] = str(parser.CurrentLineNumber)
        builder.start(tag, attrs)

    def entity_decl(*_args):
        raise _EntityDeclared()

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.EntityDeclHandler = entity_decl
    try:
        parser.Parse(data, True)
        root = builder.close()
    except _EntityDeclared:
        raise Gesture3DInputError(
            f"The SVG {name} declares XML entities (<!ENTITY> in its DOCTYPE, line "
            f"{parser.CurrentLineNumber}), which are refused for safety: re-export it as "
            "plain SVG (e.g. Inkscape 'Plain SVG').") from None
    except expat.ExpatError as e:
        raise Gesture3DInputError(
            f"The SVG {name} is not well-formed XML ({expat.ErrorString(e.code)} at line "
            f"{e.lineno}, column {e.offset + 1}): fix the file or re-export it.") from None
    except (AssertionError, ValueError, TypeError):  # TreeBuilder state errors
        raise Gesture3DInputError(
            f"The SVG {name} is not well-formed XML: fix the file or re-export it.") from None
    ns, local = _split_tag(root.tag)
    if local != "svg" or ns not in ("", SVG_NS):
        shown = local if not ns else f"{local} (namespace {ns})"
        raise Gesture3DInputError(
            f"The file {name} is not an SVG drawing: its root element is <{shown}>, "
            "not <svg>. Export the drawing as SVG.")
    return root


def _split_tag(tag: str) -> tuple[str, str]:
    """``(namespace, local name)`` of an expat ``"namespace local"`` name."""
    ns, _, local = tag.rpartition(" ")
    return ns, local


# --------------------------------------------------------------------------- numbers

def _numbers(text: str, what: str) -> list[float]:
    """Strictly parse a whitespace/comma separated list of SVG numbers (finite)."""
    if len(text) > MAX_ATTRIBUTE_CHARS:
        raise _PathDataError(f"{what} is longer than {MAX_ATTRIBUTE_CHARS} characters")
    tokens = _NUMBER_RE.findall(text)
    if not _SEPARATORS_RE.match(_NUMBER_RE.sub(" ", text)):
        bad = _NUMBER_RE.sub(" ", text).replace(",", " ").split()[0]
        raise _PathDataError(f"{what} contains {bad[:20]!r}, which is not a number")
    values = [float(t) for t in tokens]
    if not all(map(math.isfinite, values)):
        raise _PathDataError(f"{what} contains a number too large to represent")
    return values


def _transform(text) -> np.ndarray:
    """``(3, 3) float``: the affine matrix of an SVG ``transform`` list (None → identity)."""
    m = np.eye(3)
    if text is None or text.strip() in ("", "none"):
        return m
    pos = 0
    for match in _TRANSFORM_RE.finditer(text):
        if match.start() != pos:
            break
        pos = match.end()
        kind = match.group(1)
        args = _numbers(match.group(2), f"transform {kind}()")
        if len(args) not in _TRANSFORM_NARGS[kind]:
            raise _PathDataError(f"transform {kind}() takes {' or '.join(map(str, _TRANSFORM_NARGS[kind]))} "
                                 f"numbers, got {len(args)}")
        m = m @ _transform_matrix(kind, args)
    if not _SEPARATORS_RE.match(text, pos):
        raise _PathDataError(f"transform {text[:60]!r} is not a valid SVG transform list")
    if not np.isfinite(m).all():
        raise _PathDataError(f"transform {text[:60]!r} is too large to represent")
    return m


def _transform_matrix(kind: str, a: list[float]) -> np.ndarray:
    """``(3, 3) float`` for one transform function with its arguments."""
    m = np.eye(3)
    if kind == "matrix":
        m[0, :] = a[0], a[2], a[4]
        m[1, :] = a[1], a[3], a[5]
    elif kind == "translate":
        m[0, 2] = a[0]
        m[1, 2] = a[1] if len(a) > 1 else 0.0
    elif kind == "scale":
        m[0, 0] = a[0]
        m[1, 1] = a[1] if len(a) > 1 else a[0]
    elif kind == "rotate":
        ang = math.radians(a[0] % 360.0)
        c, s = math.cos(ang), math.sin(ang)
        cx, cy = (a[1], a[2]) if len(a) == 3 else (0.0, 0.0)
        m[:2, :2] = [[c, -s], [s, c]]
        m[0, 2] = cx - c * cx + s * cy
        m[1, 2] = cy - s * cx - c * cy
    elif kind == "skewX":
        m[0, 1] = math.tan(math.radians(a[0]))
    else:  # skewY
        m[1, 0] = math.tan(math.radians(a[0]))
    return m


def _length(text, reference: float, default: float) -> float:
    """A length attribute in user units (``"10"``, ``"2mm"``, ``"50%"`` of ``reference``)."""
    if text is None:
        return default
    match = _LENGTH_RE.match(text)
    if not match:
        raise _PathDataError(f"{text[:40]!r} is not a length (a number, optionally with a unit)")
    value = float(match.group(1))
    unit = match.group(2).lower() if match.group(2) else None
    value = value * reference / 100.0 if unit == "%" else value * _UNIT_PX[unit]
    if not math.isfinite(value):
        raise _PathDataError(f"{text[:40]!r} is too large to represent")
    return value


def _style(elem: ET.Element) -> dict:
    """The element's ``display`` / ``visibility`` (presentation attribute, then ``style``)."""
    props = {}
    for key in ("display", "visibility"):
        if key in elem.attrib:
            props[key] = elem.attrib[key].strip().lower()
    style = elem.get("style")
    if style:
        for decl in style.split(";"):
            key, sep, value = decl.partition(":")
            key = key.strip().lower()
            if sep and key in ("display", "visibility"):
                props[key] = value.replace("!important", "").strip().lower()
    return props


# --------------------------------------------------------------------------- geometry

def _line_cubic(p0: complex, p1: complex) -> tuple:
    """The straight segment p0→p1 as cubic control points (zero second differences)."""
    d = (p1 - p0) / 3.0
    return (p0, p0 + d, p1 - d, p1)


def _quad_cubic(p0: complex, c: complex, p1: complex) -> tuple:
    """A quadratic Bézier as the identical cubic (degree elevation)."""
    return (p0, p0 + (c - p0) * (2.0 / 3.0), p1 + (c - p1) * (2.0 / 3.0), p1)


def _ellipse_arc_cubics(center: complex, rx: float, ry: float, phi: float,
                        theta1: float, dtheta: float) -> list:
    """Cubics approximating an elliptical arc (pieces of at most 30°, error ≈ 4e-7·r).

    The ellipse point at angle θ is ``center + e^{iφ}(rx cos θ + i ry sin θ)``; the arc runs
    from θ1 to θ1 + Δθ. Returns a list of 4-tuples of complex control points.
    """
    n = max(1, math.ceil(abs(dtheta) / _ARC_PIECE - 1e-9))
    d = dtheta / n
    k = 4.0 / 3.0 * math.tan(d / 4.0)
    rot = complex(math.cos(phi), math.sin(phi))
    c, s = math.cos(theta1), math.sin(theta1)
    p_prev, t_prev = center + rot * complex(rx * c, ry * s), rot * complex(-rx * s, ry * c)
    out = []
    for i in range(1, n + 1):
        b = theta1 + d * i
        c, s = math.cos(b), math.sin(b)
        p, t = center + rot * complex(rx * c, ry * s), rot * complex(-rx * s, ry * c)
        out.append((p_prev, p_prev + k * t_prev, p - k * t, p))
        p_prev, t_prev = p, t
    return out


def _endpoint_arc_cubics(p0: complex, p1: complex, rx: float, ry: float, phi_deg: float,
                         large: bool, sweep: bool) -> list:
    """Cubics of an SVG endpoint-parameterised arc (SVG implementation notes F.6).

    Coincident endpoints → no segment; a zero radius, a degenerate ellipse (axis ratio
    > 1e12) or radii so large that the ellipse is flat over the chord (radius > 1e6 ×
    chord, including large-arc ones) → a straight line.
    Radii too small are scaled up as the spec says. Computed in normalised coordinates, so
    huge radii cannot overflow.
    """
    if p0 == p1:
        return []
    rx, ry = abs(rx), abs(ry)
    if rx == 0.0 or ry == 0.0 or max(rx, ry) > 1e12 * min(rx, ry):   # flat ellipse
        return [_line_cubic(p0, p1)]
    phi = math.radians(phi_deg % 360.0)
    rot = complex(math.cos(phi), math.sin(phi))
    h = (p0 - p1) / 2.0 / rot                # half-chord in the ellipse's axis frame
    a, b = h.real / rx, h.imag / ry          # ... and in units of the radii
    r = math.hypot(a, b)                     # (no overflow for tiny radii)
    if not math.isfinite(r) or r < 1e-6:
        return [_line_cubic(p0, p1)]
    if r > 1.0:                              # radii too small: scale them up (F.6.6)
        rx, ry, a, b, r = rx * r, ry * r, a / r, b / r, 1.0
    lam = r * r
    coef = math.sqrt(max(0.0, (1.0 - lam) / lam))
    if large == sweep:
        coef = -coef
    # centre in the axis frame is (coef·rx·b, −coef·ry·a); unit-circle start/end vectors:
    u1 = complex(a - coef * b, b + coef * a)
    u2 = complex(-a - coef * b, -b + coef * a)
    centre = rot * complex(coef * rx * b, -coef * ry * a) + (p0 + p1) / 2.0
    theta1 = math.atan2(u1.imag, u1.real)
    dtheta = math.atan2(u1.real * u2.imag - u1.imag * u2.real, u1.real * u2.real + u1.imag * u2.imag)
    if not sweep and dtheta > 0:
        dtheta -= 2 * math.pi
    elif sweep and dtheta < 0:
        dtheta += 2 * math.pi
    cubics = _ellipse_arc_cubics(centre, rx, ry, phi, theta1, dtheta)
    cubics[0] = (p0,) + cubics[0][1:]          # exact endpoints, no round-off gaps
    cubics[-1] = cubics[-1][:3] + (p1,)
    return cubics


def _parse_path_data(d: str) -> list:
    """Parse SVG path data into subpaths.

    Returns a list of ``(segments, closed)``: ``segments`` is a list of 4-tuples of complex
    cubic control points (local user units), ``closed`` is True for a subpath ended by
    ``Z``. Raises :class:`_PathDataError` on any syntax error or non-finite number.
    """
    if len(d) > MAX_ATTRIBUTE_CHARS:
        raise _PathDataError(f"the path data is longer than {MAX_ATTRIBUTE_CHARS} characters")
    tokens = _PATH_TOKEN_RE.findall(d)
    rest = _PATH_TOKEN_RE.sub(" ", d)
    if not _SEPARATORS_RE.match(rest):
        bad = rest.replace(",", " ").split()[0]
        raise _PathDataError(f"the path data contains {bad[:20]!r}, which is neither a path "
                             "command nor a number")
    subpaths, segs = [], []
    cur = start = 0j
    cmd = None
    last_kind, last_ctrl = "", 0j   # for the S / T reflections
    i, n = 0, len(tokens)
    n_segments = 0
    have_moveto = False
    while i < n:
        tok = tokens[i]
        if tok in _PATH_COMMANDS:
            cmd = tok
            i += 1
        elif cmd is None:
            raise _PathDataError("the path data must begin with a moveto command (M)")
        elif cmd in "Zz":
            raise _PathDataError(f"the number {tok!r} follows a closepath (Z)")
        up, rel = cmd.upper(), cmd.islower()
        if up != "M" and not have_moveto:
            raise _PathDataError("the path data must begin with a moveto command (M)")
        have_moveto = True
        if up == "Z":
            if cur != start:
                segs.append(_line_cubic(cur, start))
            if segs:
                subpaths.append((segs, True))
                n_segments += len(segs)
                segs = []
            cur = start
            last_kind = ""
            continue
        k = _PATH_NARGS[up]
        if up == "A":
            v, i = _arc_arguments(tokens, i)
        else:
            try:
                v = [float(t) for t in tokens[i:i + k]]
            except ValueError:
                v = []
            if len(v) != k:
                raise _PathDataError(f"the path command {cmd!r} needs {k} numbers")
            i += k
        base = cur if rel else 0j
        kind = ""
        if up == "M":
            if segs:
                subpaths.append((segs, False))
                n_segments += len(segs)
                segs = []
            cur = start = base + complex(v[0], v[1])
            cmd = "l" if rel else "L"
        elif up == "L":
            p = base + complex(v[0], v[1])
            segs.append(_line_cubic(cur, p))
            cur = p
        elif up == "H":
            p = complex((cur.real if rel else 0.0) + v[0], cur.imag)
            segs.append(_line_cubic(cur, p))
            cur = p
        elif up == "V":
            p = complex(cur.real, (cur.imag if rel else 0.0) + v[0])
            segs.append(_line_cubic(cur, p))
            cur = p
        elif up == "C":
            c1, c2, p = base + complex(v[0], v[1]), base + complex(v[2], v[3]), base + complex(v[4], v[5])
            segs.append((cur, c1, c2, p))
            cur, kind, last_ctrl = p, "C", c2
        elif up == "S":
            c1 = 2 * cur - last_ctrl if last_kind == "C" else cur
            c2, p = base + complex(v[0], v[1]), base + complex(v[2], v[3])
            segs.append((cur, c1, c2, p))
            cur, kind, last_ctrl = p, "C", c2
        elif up == "Q":
            c, p = base + complex(v[0], v[1]), base + complex(v[2], v[3])
            segs.append(_quad_cubic(cur, c, p))
            cur, kind, last_ctrl = p, "Q", c
        elif up == "T":
            c = 2 * cur - last_ctrl if last_kind == "Q" else cur
            p = base + complex(v[0], v[1])
            segs.append(_quad_cubic(cur, c, p))
            cur, kind, last_ctrl = p, "Q", c
        else:  # A
            p = base + complex(v[5], v[6])
            if not (math.isfinite(v[2]) and math.isfinite(p.real) and math.isfinite(p.imag)
                    and math.isfinite(cur.real) and math.isfinite(cur.imag)):
                raise _PathDataError("the path data contains a number too large to represent")
            segs.extend(_endpoint_arc_cubics(cur, p, v[0], v[1], v[2], v[3] != 0.0, v[4] != 0.0))
            cur = p
        last_kind = kind
        if len(segs) + n_segments > MAX_SEGMENTS:
            raise _PathDataError(f"the path has more than {MAX_SEGMENTS} segments")
    if segs:
        subpaths.append((segs, False))
    return subpaths


def _arc_arguments(tokens: list, i: int) -> tuple[list, int]:
    """The 7 numbers of one arc command from ``tokens[i:]`` (flags may be run together,
    e.g. ``"1110"`` = flags 1, 1 and the number 10). Returns ``(values, next index)``."""
    values = []
    while len(values) < 7:
        if i >= len(tokens) or tokens[i] in _PATH_COMMANDS:
            raise _PathDataError("the path command 'A' needs 7 numbers")
        tok = tokens[i]
        if len(values) in (3, 4):
            if tok[0] not in "01":
                raise _PathDataError(f"an arc flag must be 0 or 1, got {tok[:20]!r}")
            values.append(float(tok[0]))
            if len(tok) > 1:
                if not _NUMBER_FULL_RE.match(tok[1:]):
                    raise _PathDataError(f"an arc flag must be 0 or 1, got {tok[:20]!r}")
                tokens[i] = tok[1:]
            else:
                i += 1
        else:
            values.append(float(tok))
            i += 1
    return values, i


# --------------------------------------------------------------------------- tree walk

class _Collector:
    """Walks the tree and collects the visible geometry.

    ``collect()`` returns a list of ``(ctrl, closed)``: ``ctrl`` is ``(K, 4) complex``, the
    cubic control points of one subpath in root user units (``u + i·v``).
    """

    def __init__(self, root: ET.Element, name: str):
        self.root = root
        self.name = name
        self.subpaths = []
        self.n_segments = 0
        self.n_elements = 0
        self._ids = None
        self._active = set()   # id() of the elements on the current walk path (cycles)

    def collect(self) -> list:
        root = self.root
        self._check_root_viewbox(root)
        viewport = self._root_viewport(root)
        props = _style(root)
        if props.get("display") == "none":
            return []
        visible = props.get("visibility", "visible") not in ("hidden", "collapse")
        self._active.add(id(root))
        with np.errstate(all="ignore"):
            for child in root:
                self._walk(child, np.eye(3), visible, viewport, 1)
        return self.subpaths

    # ---- helpers
    def _where(self, elem: ET.Element) -> str:
        _, local = _split_tag(elem.tag)
        ident = elem.get("id")
        return f"<{local}{' id=' + repr(ident) if ident else ''}> at line {elem.get(_LINE_KEY, '?')}"

    def _fail(self, elem: ET.Element, problem: str, todo: str = "fix it or re-export the drawing"):
        raise Gesture3DInputError(f"The SVG {self.name}: {self._where(elem)}: {problem}: {todo}.")

    def _check_root_viewbox(self, root: ET.Element):
        """A root viewBox of zero or negative width or height renders nothing (SVG 2
        §8.6): refused, where a nested one only hides its own content."""
        try:
            vb = _numbers(root.get("viewBox", ""), "viewBox")
        except _PathDataError:
            return      # unreadable: ignored, as renderers do
        if len(vb) == 4 and (vb[2] <= 0 or vb[3] <= 0):
            self._fail(root, f"its viewBox {root.get('viewBox').strip()!r} has a "
                             f"{'zero' if min(vb[2], vb[3]) == 0 else 'negative'} width or "
                             "height, so the drawing shows nothing",
                       "give the viewBox the drawing's size or remove it")

    def _root_viewport(self, root: ET.Element) -> tuple[float, float]:
        """``(w, h)`` of the root user space, for percentages (viewBox, else 300×150)."""
        try:
            vb = _numbers(root.get("viewBox", ""), "viewBox")
        except _PathDataError:
            vb = []
        if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
            return vb[2], vb[3]
        return 300.0, 150.0

    def _id_map(self) -> dict:
        if self._ids is None:
            self._ids = {}
            for el in self.root.iter():
                ident = el.get("id")
                if ident is not None:
                    self._ids.setdefault(ident, el)
        return self._ids

    # ---- walk
    def _walk(self, elem, ctm, visible, viewport, depth):
        """Visit ``elem`` with the parent's ``ctm : (3, 3)`` (local → root user units)."""
        ns, tag = _split_tag(elem.tag)
        if ns not in ("", SVG_NS):
            return
        self.n_elements += 1
        if self.n_elements > MAX_ELEMENTS:
            raise Gesture3DInputError(
                f"The SVG {self.name} has more than {MAX_ELEMENTS} elements (after expanding "
                "<use> references): simplify the drawing.")
        if depth > MAX_DEPTH:
            self._fail(elem, f"elements are nested more than {MAX_DEPTH} deep",
                       "flatten the groups of the drawing")
        if tag not in _CONTAINERS and tag not in _SHAPES and tag not in ("use", "svg"):
            return
        props = _style(elem)
        if props.get("display") == "none":
            return
        vis = props.get("visibility", "inherit")
        if vis in ("hidden", "collapse"):
            visible = False
        elif vis == "visible":
            visible = True
        local = ctm
        if "transform" in elem.attrib:
            try:
                local = ctm @ _transform(elem.get("transform"))
            except _PathDataError as e:
                self._fail(elem, str(e))
        self._active.add(id(elem))
        try:
            if tag in _CONTAINERS:
                for child in elem:
                    self._walk(child, local, visible, viewport, depth + 1)
            elif tag == "svg":
                self._nested_viewport(elem, elem, local, visible, viewport, depth)
            elif tag == "use":
                self._use(elem, local, visible, viewport, depth)
            elif visible:
                self._shape(elem, tag, local, viewport)
        finally:
            self._active.discard(id(elem))

    def _nested_viewport(self, elem, size_from, ctm, visible, viewport, depth):
        """Children of a nested ``<svg>`` (or a ``<symbol>`` used with a size)."""
        try:
            ref_x, ref_y = viewport
            x = _length(size_from.get("x"), ref_x, 0.0) if size_from is elem else 0.0
            y = _length(size_from.get("y"), ref_y, 0.0) if size_from is elem else 0.0
            w = _length(size_from.get("width"), ref_x, ref_x)
            h = _length(size_from.get("height"), ref_y, ref_y)
        except _PathDataError as e:
            self._fail(size_from, str(e))
        if w <= 0 or h <= 0:
            return
        try:
            vb = _numbers(elem.get("viewBox", ""), "viewBox")
        except _PathDataError:
            vb = []
        m = np.eye(3)
        m[0, 2], m[1, 2] = x, y
        inner = (w, h)
        if len(vb) == 4 and vb[2] >= 0 and vb[3] >= 0:
            if vb[2] == 0 or vb[3] == 0:
                return
            m = m @ _viewbox_matrix(vb, w, h, elem.get("preserveAspectRatio", ""))
            inner = (vb[2], vb[3])
        for child in elem:
            self._walk(child, ctm @ m, visible, inner, depth + 1)

    def _use(self, elem, ctm, visible, viewport, depth):
        """A ``<use href="#id">``: the referenced element drawn at the use's place."""
        href = elem.get(XLINK_NS + " href")
        if href is None:
            href = elem.get("href")
        if not href or not href.strip().startswith("#"):
            return
        target = self._id_map().get(href.strip()[1:])
        if target is None:
            return
        if id(target) in self._active:
            self._fail(elem, f"it refers to {href.strip()!r}, which contains it (a circular reference)",
                       "remove the circular <use>")
        try:
            x = _length(elem.get("x"), viewport[0], 0.0)
            y = _length(elem.get("y"), viewport[1], 0.0)
        except _PathDataError as e:
            self._fail(elem, str(e))
        if x or y:
            shift = np.eye(3)
            shift[0, 2], shift[1, 2] = x, y
            ctm = ctm @ shift
        ns, tag = _split_tag(target.tag)
        self._active.add(id(target))
        try:
            if tag == "symbol" and ns in ("", SVG_NS):
                props = _style(target)
                if props.get("display") == "none":
                    return
                if elem.get("width") is not None or elem.get("height") is not None:
                    self._nested_viewport(target, elem, ctm, visible, viewport, depth + 1)
                else:
                    for child in target:
                        self._walk(child, ctm, visible, viewport, depth + 2)
            else:
                self._active.discard(id(target))
                self._walk(target, ctm, visible, viewport, depth + 1)
        finally:
            self._active.discard(id(target))

    def _shape(self, elem, tag, ctm, viewport):
        """Add the subpaths of one shape element, transformed by ``ctm : (3, 3)``."""
        try:
            subpaths = _shape_subpaths(elem, tag, viewport)
        except _PathDataError as e:
            self._fail(elem, str(e))
        for segs, closed in subpaths:
            ctrl = np.array(segs, dtype=np.complex128).reshape(-1, 4)
            if not np.isfinite(ctrl).all():
                self._fail(elem, "it has a coordinate too large to represent")
            x, y = ctrl.real, ctrl.imag
            u = ctm[0, 0] * x + ctm[0, 1] * y + ctm[0, 2]
            v = ctm[1, 0] * x + ctm[1, 1] * y + ctm[1, 2]
            if not (np.isfinite(u).all() and np.isfinite(v).all()) or max(
                    np.abs(u).max(), np.abs(v).max()) > MAX_COORDINATE:
                self._fail(elem, f"its coordinates exceed ±{MAX_COORDINATE:g} user units",
                           "check its numbers, units and transforms")
            if np.ptp(u) == 0 and np.ptp(v) == 0:
                continue   # degenerate: a single point
            self.subpaths.append((u + 1j * v, closed))
            self.n_segments += len(ctrl)
            if self.n_segments > MAX_SEGMENTS:
                raise Gesture3DInputError(
                    f"The SVG {self.name} has more than {MAX_SEGMENTS} path segments: "
                    "simplify the drawing.")


def _viewbox_matrix(vb: list, w: float, h: float, par: str) -> np.ndarray:
    """``(3, 3)``: viewBox ``[x, y, vw, vh]`` → a ``w × h`` viewport (preserveAspectRatio)."""
    words = par.split()
    align = words[0] if words else "xMidYMid"
    slice_ = len(words) > 1 and words[1] == "slice"
    sx, sy = w / vb[2], h / vb[3]
    tx = ty = 0.0
    if align != "none":
        sx = sy = max(sx, sy) if slice_ else min(sx, sy)
        fx = 0.0 if "xMin" in align else 1.0 if "xMax" in align else 0.5
        fy = 0.0 if "YMin" in align else 1.0 if "YMax" in align else 0.5
        tx, ty = fx * (w - vb[2] * sx), fy * (h - vb[3] * sy)
    m = np.eye(3)
    m[0, 0], m[1, 1] = sx, sy
    m[0, 2], m[1, 2] = tx - vb[0] * sx, ty - vb[1] * sy
    return m


def _shape_subpaths(elem: ET.Element, tag: str, viewport) -> list:
    """``[(segments, closed), ...]`` of one shape element in its local user units.

    ``segments`` is a list of 4-tuples of complex cubic control points. Degenerate shapes
    (zero radius, zero width, fewer than 2 points) give ``[]``.
    """
    vw, vh = viewport
    vd = math.sqrt((vw * vw + vh * vh) / 2.0)
    get = elem.get
    if tag == "path":
        d = get("d")
        return _parse_path_data(d) if d else []
    if tag == "line":
        p0 = complex(_length(get("x1"), vw, 0.0), _length(get("y1"), vh, 0.0))
        p1 = complex(_length(get("x2"), vw, 0.0), _length(get("y2"), vh, 0.0))
        return [([_line_cubic(p0, p1)], False)] if p0 != p1 else []
    if tag in ("polyline", "polygon"):
        values = _numbers(get("points", ""), "the points list")
        if len(values) % 2:
            raise _PathDataError(f"the points list has an odd number of values ({len(values)})")
        if len(values) // 2 > MAX_SEGMENTS:
            raise _PathDataError(f"the points list has more than {MAX_SEGMENTS} points")
        if len(values) < 4:
            return []
        pts = np.array(values, dtype=np.float64).reshape(-1, 2) @ np.array([1.0, 1j])
        closed = tag == "polygon"
        if closed and pts[-1] != pts[0]:
            pts = np.append(pts, pts[:1])
        d = (pts[1:] - pts[:-1]) / 3.0
        ctrl = np.column_stack([pts[:-1], pts[:-1] + d, pts[1:] - d, pts[1:]])
        return [(ctrl, closed)]
    if tag == "rect":
        x, y = _length(get("x"), vw, 0.0), _length(get("y"), vh, 0.0)
        w, h = _length(get("width"), vw, 0.0), _length(get("height"), vh, 0.0)
        if w <= 0 or h <= 0:
            return []
        rx = _length(get("rx"), vw, -1.0) if get("rx", "auto").strip() != "auto" else -1.0
        ry = _length(get("ry"), vh, -1.0) if get("ry", "auto").strip() != "auto" else -1.0
        rx, ry = (ry if rx < 0 else rx), (rx if ry < 0 else ry)
        rx, ry = min(max(rx, 0.0), w / 2), min(max(ry, 0.0), h / 2)
        return [(_rect_segments(x, y, w, h, rx, ry), True)]
    if tag == "circle":
        r = _length(get("r"), vd, 0.0)
        rx = ry = r
    else:  # ellipse
        rx_s, ry_s = get("rx", "auto").strip(), get("ry", "auto").strip()
        rx = _length(rx_s, vw, -1.0) if rx_s != "auto" else -1.0
        ry = _length(ry_s, vh, -1.0) if ry_s != "auto" else -1.0
        rx, ry = (ry if rx < 0 else rx), (rx if ry < 0 else ry)
    if rx <= 0 or ry <= 0:
        return []
    c = complex(_length(get("cx"), vw, 0.0), _length(get("cy"), vh, 0.0))
    return [(_ellipse_arc_cubics(c, rx, ry, 0.0, 0.0, 2 * math.pi), True)]


def _rect_segments(x, y, w, h, rx, ry) -> list:
    """Cubic segments of a (rounded) rectangle, clockwise from the top-left corner."""
    if rx == 0 or ry == 0:
        c = [complex(x, y), complex(x + w, y), complex(x + w, y + h), complex(x, y + h)]
        return [_line_cubic(c[i], c[(i + 1) % 4]) for i in range(4)]
    segs = []
    corners = [(x + w - rx, y + ry, -math.pi / 2), (x + w - rx, y + h - ry, 0.0),
               (x + rx, y + h - ry, math.pi / 2), (x + rx, y + ry, math.pi)]
    for k, (cx, cy, a) in enumerate(corners):
        arc = _ellipse_arc_cubics(complex(cx, cy), rx, ry, 0.0, a, math.pi / 2)
        if segs and segs[-1][3] != arc[0][0]:
            segs.append(_line_cubic(segs[-1][3], arc[0][0]))
        segs.extend(arc)
    if segs[-1][3] != segs[0][0]:
        segs.append(_line_cubic(segs[-1][3], segs[0][0]))
    return segs


# --------------------------------------------------------------------------- flattening

def _flatten(subpaths: list, tol: float) -> list:
    """Polylines of cubic subpaths.

    subpaths : list of ``(ctrl, closed)`` with ``ctrl : (K, 4) complex`` in root units
    tol : chord-error tolerance, root units

    Each cubic is cut into ``n = ceil(sqrt(0.75·M / tol))`` equal parameter steps, where
    ``M`` is the largest second difference of its control points (the standard flatness
    bound); straight segments get ``n = 1``. The total is capped by :data:`FLATTEN_BUDGET`.
    Returns a list of ``(N, 2) float`` (a closed subpath does not repeat its first point).
    """
    ctrl = np.concatenate([c for c, _ in subpaths])
    seg_counts = np.array([len(c) for c, _ in subpaths])
    p0, p1, p2, p3 = ctrl[:, 0], ctrl[:, 1], ctrl[:, 2], ctrl[:, 3]
    flat = np.maximum(np.abs(p0 - 2 * p1 + p2), np.abs(p1 - 2 * p2 + p3))
    n = np.ceil(np.sqrt(0.75 * flat / tol) - 1e-9)
    n = np.clip(np.nan_to_num(n, nan=1.0), 1, MAX_SAMPLES_PER_CURVE).astype(np.int64)
    if n.sum() > FLATTEN_BUDGET:
        n = np.maximum(1, (n * (FLATTEN_BUDGET / n.sum())).astype(np.int64))
    seg_start = np.cumsum(n) - n                       # first sample of each segment
    owner = np.repeat(np.arange(len(ctrl)), n)
    t = (np.arange(n.sum()) - seg_start[owner] + 1) / n[owner]
    s = 1.0 - t
    pts = (s ** 3) * p0[owner] + (3 * s * s * t) * p1[owner] + (3 * s * t * t) * p2[owner] \
        + (t ** 3) * p3[owner]
    first_seg = np.cumsum(seg_counts) - seg_counts
    where = seg_start[first_seg]
    pts = np.insert(pts, where, p0[first_seg])
    xy = np.column_stack([pts.real, pts.imag])
    strokes = np.split(xy, (where + np.arange(len(where)))[1:])
    out = []
    for stroke, (_, closed) in zip(strokes, subpaths):
        if closed and len(stroke) > 2 and np.array_equal(stroke[0], stroke[-1]):
            stroke = stroke[:-1]
        out.append(stroke)
    return out


def _build_drawing(subpaths: list, name: str, step) -> Drawing:
    """Flatten, choose the step, resample; raise when nothing visible remains."""
    empty = Gesture3DInputError(
        f"The SVG {name} has no visible strokes (paths, lines, polylines, shapes): export "
        "the drawing's strokes as SVG paths.")
    if not subpaths:
        raise empty
    with np.errstate(all="ignore"):
        allc = np.concatenate([c for c, _ in subpaths])
        lo = np.array([allc.real.min(), allc.imag.min()])
        hi = np.array([allc.real.max(), allc.imag.max()])
        size = float(np.hypot(*(hi - lo)))
        if not size > 0:
            raise empty
        tol = FLATTEN_TOLERANCE * size
        if step is not None:
            tol = max(min(tol, step / 4.0), 1e-7 * size)
        strokes = _flatten(subpaths, tol)
        closed = [c for _, c in subpaths]
        drawing = Drawing(strokes, name, closed)
        if step is None:
            step = DEFAULT_STEP_FRACTION * drawing.diagonal()
            if not step > 0:
                raise empty
        result = resample_drawing(drawing, step)
    keep = [k for k, s in enumerate(result.strokes)
            if len(s) >= 2 and np.isfinite(s).all() and np.ptp(s, axis=0).max() > 0]
    if not keep:
        raise empty
    return Drawing([result.strokes[k] for k in keep], name, [result.closed[k] for k in keep])
