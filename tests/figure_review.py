"""A reviewer's checks on a matplotlib figure, read from its artists after layout (before it is
written): ``review(fig)`` lists what a reviewer would send back, one line each.

* an axis (2-D, 3-D, a colour bar's) without a label, or without a unit: a label ends with its
  unit in parentheses, "x (m)", "(1)" for a dimensionless quantity (``UNIT_WORDS``); an axis of
  names (text ticks: contact sets) needs a label, not a unit;
* a panel without a title, or two panels with the same title;
* a legend whose box overlaps plotted data (lines, markers, patches, collections, images, in
  display coordinates, in any panel of the figure), or text (a title, a label, tick labels);
* a colour of the data that no legend names, in a panel of more than one colour (a colour-mapped
  artist needs a colour bar instead; the zero line of an axis needs nothing);
* a log axis over round-off: data spanning more than 1/ROUND_OFF, or values it cannot show (<= 0);
* an integer quantity drawn as a histogram: contiguous bins narrower than 1 whose non-empty bins
  each hold an integer.

Computed from matplotlib's own geometry (the legend's window extent, each artist's path through
its transform), not from what the figure code meant to draw.
"""

from __future__ import annotations

import re

import numpy as np

#: a log axis may span this fraction of its largest value, not less (fundamental.figures.ROUND_OFF
#: draws round-off at the floor 1e-12; a little slack for the markers' own values)
ROUND_OFF = 1e-12 * (1 - 1e-9)
#: words that make a parenthesised label ending a unit: SI symbols, the thesis examples' units,
#: "1" for a dimensionless quantity
UNIT_WORDS = re.compile(r"(?<![A-Za-z0-9_])(m|N|rad|deg|s|kg|SI|1|length unit|force unit)(?![A-Za-z0-9_])")
#: pixels a legend may touch a text's box by: that box holds the line's whole height, descent and
#: leading included, beyond the letters
TEXT_SLACK = 3.0
#: a label's trailing parenthesised unit (one level of nesting: "(SI: m/N, rad/(N m))")
TRAILING_UNIT = re.compile(r"\(((?:[^()]|\([^()]*\))*)\)\s*$")


def has_unit(label: str) -> bool:
    """Whether ``label`` ends with its unit in parentheses, a unit the vocabulary knows."""
    m = TRAILING_UNIT.search(label.strip())
    return bool(m and UNIT_WORDS.search(m.group(1)))


def _colorbar_axes(fig) -> dict:
    """Colour bar axes -> the colour bar."""
    out = {}
    for ax in fig.axes:
        cb = getattr(ax, "_colorbar", None)
        if cb is not None:
            out[ax] = cb
    return out


def _number(text: str) -> bool:
    try:
        float(text.replace("\N{MINUS SIGN}", "-"))
        return True
    except ValueError:
        return False


def _categorical(axis) -> bool:
    """An axis of names: its ticks are set as text (not formatted numbers), and not numbers."""
    from matplotlib.ticker import LogFormatter, ScalarFormatter

    if isinstance(axis.get_major_formatter(), (ScalarFormatter, LogFormatter)):
        return False
    labels = [t.get_text().strip() for t in axis.get_ticklabels()]
    labels = [t for t in labels if t]
    return bool(labels) and not all(_number(t) for t in labels)


def _shown(ax) -> bool:
    """Whether ``ax`` draws its axes (a 3-D one keeps ``axison`` off and draws its own)."""
    return ax.get_visible() and (getattr(ax, "_axis3don", True) if getattr(ax, "name", "") == "3d" else ax.axison)


def _axis_labels(fig, cbars) -> list:
    problems = []
    for n, ax in enumerate(fig.axes):
        if not _shown(ax):
            continue
        if ax in cbars:
            cb = cbars[ax]
            label = (ax.get_ylabel() if cb.orientation == "vertical" else ax.get_xlabel()).strip()
            if not label:
                problems.append(f"panel {n}: a colour bar without a label")
            elif not has_unit(label):
                problems.append(f"panel {n}: the colour bar {label!r} has no unit")
            continue
        names = ("x", "y", "z") if getattr(ax, "name", "") == "3d" else ("x", "y")
        for a in names:
            axis = getattr(ax, f"{a}axis")
            if not axis.get_visible():
                continue
            label = axis.get_label_text().strip()
            if not label:
                problems.append(f"panel {n} ({ax.get_title()!r}): the {a} axis has no label")
            elif not has_unit(label) and not _categorical(axis):
                problems.append(f"panel {n} ({ax.get_title()!r}): the {a} axis {label!r} has no unit")
    return problems


def _titles(fig, cbars) -> list:
    problems, seen = [], {}
    for n, ax in enumerate(fig.axes):
        if ax in cbars or not ax.get_visible():
            continue
        title = " ".join(ax.get_title(loc) for loc in ("left", "center", "right")).strip()
        if not title:
            problems.append(f"panel {n}: no title")
        elif title in seen:
            problems.append(f"panels {seen[title]} and {n}: the same title {title!r}")
        else:
            seen[title] = n
    return problems


# -- what is drawn, in display coordinates ---------------------------------------------------------
def _data_artists(ax):
    from matplotlib.collections import Collection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    frame = {id(s) for s in ax.spines.values()} | {id(ax.patch), id(ax.get_legend())}
    for a in ax.get_children():
        if id(a) in frame or not a.get_visible():
            continue
        if isinstance(a, (Line2D, Patch, Collection, AxesImage)):
            yield a


def _filled(artist) -> bool:
    from matplotlib.colors import to_rgba

    try:
        return bool(artist.get_fill()) and to_rgba(artist.get_facecolor())[3] > 0
    except (AttributeError, ValueError):
        return False


def _paths(artist):
    """(path in display coordinates, filled, marker radius in pixels) of what ``artist`` draws."""
    from matplotlib.collections import Collection, PathCollection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from matplotlib.path import Path

    if isinstance(artist, Line2D):
        xy = artist.get_transform().transform(np.asarray(artist.get_xydata(), dtype=float))
        radius = 0.0 if artist.get_marker() in (None, "None", "", " ") else \
            artist.get_markersize() * artist.figure.dpi / 72 / 2
        ok = np.all(np.isfinite(xy), axis=1)
        for piece in np.split(xy, np.flatnonzero(~ok)):  # NaN breaks a line
            piece = piece[np.all(np.isfinite(piece), axis=1)]
            if len(piece) and artist.get_linestyle() not in ("None", "", " "):
                yield Path(piece), False, radius
            elif len(piece):
                for p in piece:
                    yield Path(p[None]), False, radius
    elif isinstance(artist, PathCollection):  # scatter: markers at the offsets
        xy = artist.get_offset_transform().transform(np.asarray(artist.get_offsets(), dtype=float))
        sizes = artist.get_sizes()
        radius = float(np.sqrt(sizes.max()) * artist.figure.dpi / 72 / 2) if len(sizes) else 3.0
        for p in xy[np.all(np.isfinite(xy), axis=1)]:
            yield Path(p[None]), False, radius
    elif isinstance(artist, Collection):
        t = artist.get_transform()
        filled = len(artist.get_facecolor()) > 0 and np.any(np.asarray(artist.get_facecolor())[:, 3] > 0)
        for p in artist.get_paths():
            yield t.transform_path(p), bool(filled), 0.0
    elif isinstance(artist, AxesImage):
        b = artist.get_window_extent()
        yield Path([[b.x0, b.y0], [b.x1, b.y0], [b.x1, b.y1], [b.x0, b.y1], [b.x0, b.y0]], closed=True), True, 0.0
    else:  # a patch
        yield artist.get_transform().transform_path(artist.get_path()), _filled(artist), 0.0


def _covers(box, path, filled, radius) -> bool:
    """Whether the legend's ``box`` (display coordinates) overlaps what ``path`` draws."""
    from matplotlib.transforms import Bbox

    padded = Bbox([[box.x0 - radius, box.y0 - radius], [box.x1 + radius, box.y1 + radius]])
    v = path.vertices
    if len(v) == 1:
        return bool(padded.contains(*v[0]))
    inside = (v[:, 0] >= padded.x0) & (v[:, 0] <= padded.x1) & (v[:, 1] >= padded.y0) & (v[:, 1] <= padded.y1)
    return bool(inside.any()) or path.intersects_bbox(padded, filled=filled)


def _legends(fig) -> list:
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)


def _overlaps(fig, cbars) -> list:
    problems = []
    renderer = fig.canvas.get_renderer()
    for legend in _legends(fig):
        box = legend.get_window_extent(renderer)
        for n, ax in enumerate(fig.axes):
            if ax in cbars:
                continue
            clip = ax.get_window_extent(renderer)
            for artist in _data_artists(ax):
                for path, filled, radius in _paths(artist):
                    clipped = box if not artist.get_clip_on() else _intersection(box, clip)
                    if clipped is not None and _covers(clipped, path, filled, radius):
                        problems.append(f"a legend ({_entries(legend)}) covers {type(artist).__name__} "
                                        f"{artist.get_label()!r} of panel {n} ({ax.get_title()!r})")
                        break
                else:
                    continue
                break
    return problems


def _covered_text(fig) -> list:
    """A legend over text: a title, a label, a tick label (legible data too)."""
    from matplotlib.text import Text

    problems = []
    renderer = fig.canvas.get_renderer()
    for legend in _legends(fig):
        box = legend.get_window_extent(renderer)
        own = {id(t) for t in legend.findobj(Text)}
        for text in fig.findobj(Text):
            if id(text) in own or not text.get_visible() or not text.get_text().strip():
                continue
            if box.overlaps(text.get_window_extent(renderer).expanded(1, 1).padded(-TEXT_SLACK)):
                problems.append(f"a legend ({_entries(legend)}) covers the text {text.get_text()!r}")
    return problems


def _intersection(a, b):
    from matplotlib.transforms import Bbox

    x0, y0, x1, y1 = max(a.x0, b.x0), max(a.y0, b.y0), min(a.x1, b.x1), min(a.y1, b.y1)
    return Bbox([[x0, y0], [x1, y1]]) if x0 < x1 and y0 < y1 else None


def _entries(legend) -> str:
    texts = [t.get_text() for t in legend.get_texts()]
    return ", ".join(texts[:2]) + (", ..." if len(texts) > 2 else "")


# -- colours ---------------------------------------------------------------------------------------
def _rgb(c) -> tuple:
    from matplotlib.colors import to_rgba

    return tuple(round(x, 3) for x in to_rgba(c)[:3])


def _colours_of(artist) -> set:
    """The colours an artist draws in (none for a colour-mapped one: its colour bar tells)."""
    from matplotlib.collections import Collection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D

    if isinstance(artist, AxesImage) or (isinstance(artist, Collection) and artist.get_array() is not None):
        return set()
    if isinstance(artist, Line2D):
        return {_rgb(artist.get_color())}
    if isinstance(artist, Collection):
        faces = [f for f in artist.get_facecolor() if f[3] > 0]
        return {_rgb(c) for c in (faces if len(faces) else [e for e in artist.get_edgecolor() if e[3] > 0])}
    return {_rgb(artist.get_facecolor() if _filled(artist) else artist.get_edgecolor())}


def _zero_line(artist) -> bool:
    """An axis's zero line (axhline(0), axvline(0)): a reference, not data."""
    from matplotlib.lines import Line2D

    if not isinstance(artist, Line2D):
        return False
    x, y = (np.asarray(v, dtype=float) for v in artist.get_data())
    return bool((y.size and np.all(y == 0)) or (x.size and np.all(x == 0)))


def _legend_colours(fig) -> set:
    out = set()
    for legend in _legends(fig):
        for h in getattr(legend, "legend_handles", None) or legend.legendHandles:
            if h is None:
                continue
            try:
                out |= _colours_of(h)
            except (AttributeError, ValueError):
                pass
            for getter in ("get_color", "get_facecolor", "get_edgecolor"):
                try:
                    c = getattr(h, getter)()
                    out |= {_rgb(x) for x in (c if np.ndim(c) == 2 else [c])}
                except (AttributeError, ValueError, TypeError):
                    pass
    return out


def _colours(fig, cbars) -> list:
    problems = []
    named = _legend_colours(fig)
    mapped = {id(m) for m in fig.findobj() if getattr(m, "colorbar", None) is not None}
    for n, ax in enumerate(fig.axes):
        if ax in cbars or not _shown(ax):
            continue
        used = {}
        for artist in _data_artists(ax):
            if _zero_line(artist):
                continue
            if hasattr(artist, "get_array") and artist.get_array() is not None and id(artist) not in mapped:
                problems.append(f"panel {n} ({ax.get_title()!r}): {type(artist).__name__} is colour-mapped, "
                                "without a colour bar")
            for c in _colours_of(artist):
                used.setdefault(c, artist)
        if len(used) > 1:
            for c, artist in used.items():
                if c not in named:
                    problems.append(f"panel {n} ({ax.get_title()!r}): the colour {c} of {type(artist).__name__} "
                                    f"{artist.get_label()!r} has no legend entry")
    return problems


# -- scales and histograms -------------------------------------------------------------------------
def _values_on(ax, a: str) -> np.ndarray:
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D

    out = []
    for artist in _data_artists(ax):
        if not artist.get_transform().contains_branch(ax.transData):  # axvline: y in axes coordinates
            continue
        if isinstance(artist, Line2D):
            out.append(np.asarray(artist.get_xdata() if a == "x" else artist.get_ydata(), dtype=float))
        elif isinstance(artist, PathCollection):
            out.append(np.asarray(artist.get_offsets(), dtype=float)[:, 0 if a == "x" else 1])
    return np.concatenate(out) if out else np.zeros(0)


def _log_scales(fig, cbars) -> list:
    problems = []
    for n, ax in enumerate(fig.axes):
        if ax in cbars:
            continue
        for a in ("x", "y"):
            if getattr(ax, f"get_{a}scale")() != "log":
                continue
            v = _values_on(ax, a)
            v = v[np.isfinite(v)]
            if np.any(v <= 0):
                problems.append(f"panel {n} ({ax.get_title()!r}): values <= 0 on a log {a} axis (not drawn)")
            v = v[v > 0]
            if v.size and v.min() < ROUND_OFF * v.max():
                problems.append(f"panel {n} ({ax.get_title()!r}): a log {a} axis over round-off "
                                f"({v.min():.1e} to {v.max():.1e})")
    return problems


def _histograms(fig, cbars) -> list:
    from matplotlib.container import BarContainer

    problems = []
    for n, ax in enumerate(fig.axes):
        for container in ax.containers:
            if not isinstance(container, BarContainer) or len(container.patches) < 2:
                continue
            x = np.array([p.get_x() for p in container.patches])
            w = np.array([p.get_width() for p in container.patches])
            h = np.array([p.get_height() for p in container.patches])
            contiguous = np.allclose(x[:-1] + w[:-1], x[1:], rtol=0, atol=1e-9 * max(np.abs(x).max(), 1.0))
            if not contiguous or not np.all(w < 1):
                continue
            full = h > 0
            holds_integer = np.floor(x + w) >= np.ceil(x)  # some integer k with x <= k <= x + w
            if full.any() and np.all(holds_integer[full]):
                problems.append(f"panel {n} ({ax.get_title()!r}): integer values drawn as a histogram of "
                                f"{len(x)} bins of width {w[0]:.3g}; draw a bar per value")
    return problems


def review(fig) -> list:
    """What a reviewer would send back about ``fig``, one line each (empty: nothing)."""
    fig.canvas.draw()  # the layout, the 3-D projections and the legends' places, as written
    cbars = _colorbar_axes(fig)
    return (_axis_labels(fig, cbars) + _titles(fig, cbars) + _overlaps(fig, cbars) + _covered_text(fig)
            + _colours(fig, cbars)
            + _log_scales(fig, cbars) + _histograms(fig, cbars))
