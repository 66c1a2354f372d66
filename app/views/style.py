"""Colours and display limits shared by every panel (one place for each look-and-feel fact)."""

from __future__ import annotations

#: The one palette: a colour per compared run, in run order. The first eight are Okabe and Ito's
#: colour-blind-safe set (its yellow, too pale on white, replaced by grey), then four of Paul Tol's
#: muted set. Every other chart colour (a map's level line, its marker, Fig. 1's two patches) is
#: taken from here; the bounds are BOUND_COLOUR. A colour never carries a meaning alone: every
#: curve is named in its legend, and a second curve of a run differs by width, dash or markers.
RUN_COLOURS: tuple[str, ...] = (
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#999999",
    "#882255", "#117733", "#332288", "#AA4499",
)
#: Region colours of the three-part surface (17): far, middle, patched. Shading, then the surface
#: line; chosen away from the run colours so a trajectory never looks like the surface.
REGION_COLOURS: tuple[str, str, str] = ("#ece7f2", "#fdf3e1", "#e8e8e8")
REGION_LINE_COLOURS: tuple[str, str, str] = ("#54278f", "#8c6d31", "#252525")
BOUND_COLOUR = "#444444"

#: Samples per run the simulator keeps for the dashboard (options.max_samples).
UI_MAX_SAMPLES = 4000
#: Points per line sent to the browser (a plot is about 600 px wide).
PLOT_POINTS = 1200
#: Min/max buckets per uPlot series: two points each.
SERIES_BUCKETS = 400


def run_colour(i: int) -> str:
    return RUN_COLOURS[i % len(RUN_COLOURS)]


def hex_to_rgb(colour: str) -> tuple[int, int, int]:
    c = colour.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16)


#: The colour words a text may use, and the hex colours on screen each one names: the region
#: lines and shadings of the phase plane, then the first run colours (tests check that a word a
#: tour step uses is drawn in that step).
COLOUR_NAMES: dict[str, tuple[str, ...]] = {
    "purple": (REGION_LINE_COLOURS[0], REGION_COLOURS[0]),
    "gold": (REGION_LINE_COLOURS[1], REGION_COLOURS[1]),
    "grey": (REGION_LINE_COLOURS[2], REGION_COLOURS[2]),
    "blue": (RUN_COLOURS[0],),
    "orange": (RUN_COLOURS[1],),
    "green": (RUN_COLOURS[2],),
}
