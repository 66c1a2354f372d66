"""The 3D views: the two-link arm (one lane per compared run, the desired motion as a ghost) and,
for the Van der Pol circuit, the Lyapunov valley V = s²/2 over the phase plane with the runs on it.

``set_traces`` rebuilds what depends on the simulation; ``show(t)`` only moves things and is
called by the playback loop many times a second, so it does no more than index arrays.
"""

from __future__ import annotations

import math
from typing import Literal, Protocol

import numpy as np
import viser

from ftsmc.app.views.phase import region_bounds
from ftsmc.app.views.sampling import surface_x2
from ftsmc.app.views.style import REGION_LINE_COLOURS, hex_to_rgb, run_colour
from ftsmc.core.laws import law
from ftsmc.core.model import ArmParams, Scenario
from ftsmc.core.plants import arm_points
from ftsmc.core.trace import Trace

TRAIL_SECONDS = 0.6
#: Mesh material: the toon shader compiles in milliseconds under software WebGL, where the
#: standard (PBR) one blocks the page for seconds on its first frame (headless Chromium here).
MATERIAL: Literal["standard", "toon3", "toon5"] = "toon3"
GHOST_RGB = (150, 150, 150)


def quat_about_minus_y(angle: np.ndarray | float) -> np.ndarray:
    """wxyz of a rotation by ``angle`` about -y: +x turns towards +z (the arm's 'up')."""
    a = np.asarray(angle, dtype=np.float64) / 2.0
    z = np.zeros_like(a)
    return np.stack([np.cos(a), z, -np.sin(a), z], axis=-1)


_X_FROM_Z = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)  # cylinders are built along z


def _lighter(rgb: tuple[int, int, int], f: float = 0.55) -> tuple[int, int, int]:
    return tuple(int(c + (255 - c) * f) for c in rgb)  # type: ignore[return-value]


def _dense(points: np.ndarray, n: int = 1500) -> np.ndarray:
    """At most ``n`` points of a path, as float32 for a point cloud.

    Paths are drawn as dense point clouds: under software WebGL (headless Chromium, a laptop
    without a GPU driver) world-width line segments cost several times more per frame.
    """
    step = max(1, points.shape[0] // n)
    out = points[::step]
    return (out if out.shape[0] else points[:1]).astype(np.float32)


class SceneView(Protocol):
    kind: str  # the plant it draws ("arm" or "vdp")

    def prepare(self, sc: Scenario) -> None: ...
    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None: ...
    def show(self, t: float) -> None: ...
    def remove(self) -> None: ...
    def camera_pose(self, n_lanes: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]: ...


class _Links:
    """Two links on nested joint frames; moving the arm is two quaternion updates."""

    def __init__(self, scene: viser.SceneApi, root: str, p: ArmParams, rgb: tuple[int, int, int],
                 opacity: float | None, radius: float) -> None:
        self.j1 = scene.add_frame(f"{root}/j1", show_axes=False)
        scene.add_cylinder(f"{root}/j1/link", radius=radius, height=p.l1, color=rgb, opacity=opacity, material=MATERIAL,
                           position=(p.l1 / 2, 0.0, 0.0), wxyz=_X_FROM_Z, cast_shadow=False)
        self.j2 = scene.add_frame(f"{root}/j1/j2", show_axes=False, position=(p.l1, 0.0, 0.0))
        scene.add_icosphere(f"{root}/j1/j2/elbow", radius=radius * 1.5, color=rgb, opacity=opacity,
                            material=MATERIAL, cast_shadow=False)
        scene.add_cylinder(f"{root}/j1/j2/link", radius=radius * 0.8, height=p.l2, color=rgb, opacity=opacity, material=MATERIAL,
                           position=(p.l2 / 2, 0.0, 0.0), wxyz=_X_FROM_Z, cast_shadow=False)
        scene.add_icosphere(f"{root}/j1/j2/tip", radius=radius * 1.6, color=rgb, opacity=opacity, material=MATERIAL,
                            position=(p.l2, 0.0, 0.0), cast_shadow=False)

    def pose(self, w1: np.ndarray, w2: np.ndarray) -> None:
        self.j1.wxyz = w1
        self.j2.wxyz = w2


class ArmScene:
    """One lane per run, side by side, each with the desired motion as a grey ghost."""

    kind = "arm"
    LANE = 3.9  # m between shoulders: two arms of reach l1 + l2 never overlap
    BASE_Z = 2.0  # the shoulder height, so a hanging arm stays above the floor

    def __init__(self, scene: viser.SceneApi, params: ArmParams) -> None:
        self._scene = scene
        self._p = params
        self._root = scene.add_frame("/arm", show_axes=False)
        self._lanes: list[dict] = []
        self._key: tuple = ()

    @property
    def lane_count(self) -> int:
        return len(self._lanes)

    def prepare(self, sc: Scenario) -> None:
        """Build the lanes before the first result, posed at the initial states.

        The first render of a scene compiles its WebGL shaders; done while the page is still
        loading, it does not hold up the first plots (software WebGL takes seconds for it).
        """
        labels = tuple(r.label for r in sc.runs)
        self._build(labels)
        self._key = labels
        for i, (lane, run) in enumerate(zip(self._lanes, sc.runs)):
            w1, w2 = quat_about_minus_y(run.x0[0]), quat_about_minus_y(run.x0[1])
            lane["arm"].pose(w1, w2)
            lane["ghost"].pose(w1, w2)
            for name, size in (("path", 0.012), ("desired_path", 0.008), ("trail", 0.03)):
                self._scene.add_point_cloud(f"/arm/lane{i}/{name}", np.zeros((1, 3), np.float32), lane["rgb"],
                                            point_size=size, point_shape="circle", precision="float32")

    def _build(self, labels: tuple[str, ...]) -> None:
        for lane in self._lanes:
            lane["frame"].remove()
        self._lanes = []
        p = self._p
        for i, label in enumerate(labels):
            root = f"/arm/lane{i}"
            rgb = hex_to_rgb(run_colour(i))
            frame = self._scene.add_frame(root, show_axes=False, position=(i * self.LANE, 0.0, self.BASE_Z))
            self._scene.add_box(f"{root}/base", dimensions=(0.25, 0.25, 0.1), color=rgb, position=(0.0, 0.0, -0.05),
                                material=MATERIAL)
            self._scene.add_cylinder(f"{root}/pedestal", radius=0.05, height=self.BASE_Z - 0.1, color=(120, 120, 120),
                                     material=MATERIAL, position=(0.0, 0.0, -self.BASE_Z / 2 - 0.05))
            self._scene.add_label(f"{root}/label", label, position=(0.0, 0.0, -self.BASE_Z + 0.15),
                                  anchor="bottom-center")
            ghost = _Links(self._scene, f"{root}/ghost", p, GHOST_RGB, 0.35, 0.03)
            arm = _Links(self._scene, f"{root}/arm", p, rgb, None, 0.04)
            self._lanes.append({"frame": frame, "arm": arm, "ghost": ghost, "rgb": rgb})
        self._scene.add_grid("/arm/floor", width=len(labels) * self.LANE + 1.0, height=4.0, cell_size=0.5,
                             position=((len(labels) - 1) * self.LANE / 2, 0.0, 0.0))
        self._ticks(len(labels))

    def _ticks(self, n_lanes: int) -> None:
        """A metre scale: heights above the floor beside the first lane, reach along each lane's x."""
        old = getattr(self, "_tick_root", None)
        if old is not None:
            old.remove()  # with the labels of lanes that are gone
        self._tick_root = self._scene.add_frame("/arm/ticks", show_axes=False)
        self.tick_labels: list[str] = []
        x_left = -(self._p.l1 + self._p.l2) - 0.3
        for z in np.arange(0.0, 2 * self.BASE_Z + 0.01, 0.5):
            self.tick_labels.append(f"{z:g} m")
            self._scene.add_label(f"/arm/ticks/z{z:.1f}", f"{z:g} m", position=(x_left, 0.0, float(z)),
                                  anchor="center-right", font_screen_scale=0.8)
        for i in range(n_lanes):
            for x in (-1.0, 0.0, 1.0):  # lanes are LANE apart: wider ticks would meet the next lane's
                self.tick_labels.append(f"{x:+.3g} m" if x else "0")
                self._scene.add_label(f"/arm/ticks/lane{i}_x{x:+.2f}", f"{x:+.3g} m" if x else "0",
                                      position=(i * self.LANE + x, -2.0, 0.0), anchor="top-center",
                                      font_screen_scale=0.7)

    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None:
        key = tuple(tr.label for tr in traces)
        if key != self._key:
            self._build(key)
            self._key = key
        p = sc.plant.params if isinstance(sc.plant.params, ArmParams) else self._p
        for i, (lane, tr) in enumerate(zip(self._lanes, traces)):
            q, qd = tr["x1"], tr["xd1"]
            _, tip = arm_points(q[:, 0], q[:, 1], p)
            _, tip_d = arm_points(qd[:, 0], qd[:, 1], p)
            lane["t"] = tr.t
            lane["w1"], lane["w2"] = quat_about_minus_y(q[:, 0]), quat_about_minus_y(q[:, 1])
            lane["g1"], lane["g2"] = quat_about_minus_y(qd[:, 0]), quat_about_minus_y(qd[:, 1])
            tip3 = np.column_stack([tip[:, 0], np.zeros(len(tip)), tip[:, 1]])
            lane["tip"] = tip3.astype(np.float32)
            root = f"/arm/lane{i}"
            self._scene.add_point_cloud(f"{root}/path", _dense(tip3), _lighter(lane["rgb"]), point_size=0.012,
                                        point_shape="circle", precision="float32")
            tipd3 = np.column_stack([tip_d[:, 0], np.zeros(len(tip_d)), tip_d[:, 1]])
            self._scene.add_point_cloud(f"{root}/desired_path", _dense(tipd3), GHOST_RGB, point_size=0.008,
                                        point_shape="circle", precision="float32")
            lane["trail"] = self._scene.add_point_cloud(f"{root}/trail", lane["tip"][:1], lane["rgb"], point_size=0.03,
                                                        point_shape="circle", precision="float32")
            dt = tr.t[1] - tr.t[0] if tr.t.size > 1 else 1.0
            lane["trail_n"] = max(2, int(TRAIL_SECONDS / dt))

    def show(self, t: float) -> None:
        for lane in self._lanes:
            if "trail_n" not in lane:  # set_traces has not finished filling this lane
                continue
            k = min(int(np.searchsorted(lane["t"], t)), lane["t"].size - 1)
            lane["arm"].pose(lane["w1"][k], lane["w2"][k])
            lane["ghost"].pose(lane["g1"][k], lane["g2"][k])
            a = max(0, k - lane["trail_n"])
            stride = max(1, (k - a) // 80)
            lane["trail"].points = lane["tip"][a:k + 1:stride]

    def show_live(self, q: list[np.ndarray], qd: list[np.ndarray]) -> None:
        """Live mode: lane i's arm at the newest row of ``q[i]`` (recent joint angles, (m, 2)), its ghost
        at ``qd[i]`` and its trail along the recent tip positions."""
        for lane, qi, qdi in zip(self._lanes, q, qd):
            if "trail" not in lane:  # set_traces has not filled this lane yet
                continue
            w = quat_about_minus_y(qi[-1])
            lane["arm"].pose(w[0], w[1])
            g = quat_about_minus_y(qdi)
            lane["ghost"].pose(g[0], g[1])
            _, tip = arm_points(qi[:, 0], qi[:, 1], self._p)
            lane["trail"].points = np.column_stack([tip[:, 0], np.zeros(len(tip)), tip[:, 1]]).astype(np.float32)

    def camera_pose(self, n_lanes: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        mid = (n_lanes - 1) * self.LANE / 2
        return (mid + 0.8, -3.0 - 2.6 * n_lanes, self.BASE_Z + 1.8), (mid, 0.0, self.BASE_Z - 0.2)

    def remove(self) -> None:
        self._root.remove()


def nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """About ``n`` round tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi]."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    count = lambda st: math.floor(hi / st) - math.ceil(lo / st) + 1  # noqa: E731
    step = min((m * mag for m in (0.5, 1.0, 2.0, 5.0, 10.0)), key=lambda st: (abs(count(st) - n), -st))
    ticks = np.arange(math.ceil(lo / step) * step, hi + 1e-9 * step, step)
    return np.round(ticks, 12)


def _tick(x: float) -> str:
    return f"{x:.3g}"


def pick_on_valley(origin, direction, height, half: float, z_top: float, n: int = 2000) -> tuple[float, float] | None:
    """Where a click ray first meets the surface z = height(x, y) inside the box |x|, |y| <= half.

    ``height`` takes display coordinates (arrays) and returns display heights. The ray is
    sampled at ``n`` points and its first crossing of the sheet inside the box (from above, or from
    below after passing under a clipped rim, as the renderer's own hit test would report) refined
    by bisection.
    Returns display (x, y), or None when the ray misses.
    """
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    d = d / max(float(np.linalg.norm(d)), 1e-300)
    reach = float(np.linalg.norm(o)) + 4.0 * max(half, z_top)
    ts = np.linspace(0.0, reach, n)
    pts = o[None, :] + ts[:, None] * d[None, :]
    inside = np.flatnonzero((np.abs(pts[:, 0]) <= half) & (np.abs(pts[:, 1]) <= half))
    if inside.size < 2:
        return None
    above = pts[inside, 2] - height(pts[inside, 0], pts[inside, 1]) > 0.0
    cross = np.flatnonzero(above[:-1] != above[1:])  # the first crossing of the sheet, from either side
    if cross.size == 0 or inside[cross[0] + 1] != inside[cross[0]] + 1:
        return None
    k = int(inside[cross[0] + 1])
    side = bool(above[cross[0]])
    a, b = ts[k - 1], ts[k]
    for _ in range(50):
        m = 0.5 * (a + b)
        p = o + m * d
        if (p[2] - float(height(np.array([p[0]]), np.array([p[1]]))[0]) > 0.0) != side:
            b = m
        else:
            a = m
    p = o + b * d
    return float(p[0]), float(p[1])


class VdpScene:
    """The Lyapunov valley V = s²/2 over the phase plane (x1, x2): reaching is rolling down into it,
    sliding is moving along its floor s = 0 to the origin. Clicking the valley starts the runs from
    the state clicked."""

    kind = "vdp"
    HALF = 2.0  # half-size of the display box; each axis is scaled into it
    TOP = 1.6  # display height of the highest V drawn

    def __init__(self, scene: viser.SceneApi, on_pick=None, *, kind: str = "vdp", channel: int = 0,
                 axis_names: tuple[str, str] = ("x1", "x2")) -> None:
        # any plant without a drawing of its own shows this valley (a plug-in's: of one channel)
        self.kind = kind
        self.channel = channel
        self._axis_names = axis_names
        self._scene = scene
        self._root = scene.add_frame("/vdp", show_axes=False)
        self._runs: list[dict] = []
        self._sheets: dict[int, viser.MeshHandle] = {}
        self._key: tuple = ()
        self._on_pick = on_pick  # on_pick((x1, x2)): a click on the valley
        self._labels: list = []

    @property
    def lane_count(self) -> int:
        return len(self._runs)

    def prepare(self, sc: Scenario) -> None:
        """The run markers before the first result (see ArmScene.prepare)."""
        self._scene.add_point_cloud("/vdp/zero_line", np.zeros((1, 3), np.float32), (20, 20, 20), point_size=0.03,
                                    point_shape="circle", precision="float32")

    def _scale(self, traces: list[Trace]) -> np.ndarray:
        """Half-spans of x1 and x2 and the top V drawn (the largest V(0), so every start is on the valley)."""
        e = np.vstack([np.column_stack([tr["e1"][:, self.channel], tr["e2"][:, self.channel],
                                        0.5 * tr["s"][:, self.channel] ** 2]) for tr in traces])
        e = e[np.all(np.isfinite(e), axis=1)]
        span = np.maximum(np.abs(e).max(axis=0) if e.size else np.ones(3), [1.2, 0.5, 0.5])
        return span * np.array([1.05, 1.05, 1.1])

    def _height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Display height of the valley at display coordinates (x, y)."""
        k, f = self._k, self._f
        x1, x2 = x / k[0], y / k[1]
        s = x2 + np.interp(x1, f[0], f[1])
        return np.minimum(0.5 * s * s, self._v_top) * k[2]

    def _sheet(self, sc: Scenario, span: np.ndarray, controller: str) -> None:
        delta = sc.gain("delta", self.channel)
        self._v_top = span[2]
        k = np.array([self.HALF / span[0], self.HALF / span[1], self.TOP / span[2]])
        self._k = k
        x_all = np.linspace(-span[0], span[0], 801)
        self._f = (x_all, -surface_x2(sc, controller, x_all, self.channel))  # s(x1, 0), for picking
        x2 = np.linspace(-span[1], span[1], 48)
        # The three regions of (17) in their colours; another controller's valley in one piece.
        by_region = law(controller).surface_family == "regions"
        pieces = region_bounds(delta, -span[0], span[0]) if by_region else [(0, -span[0], span[0])]
        for region in range(3):
            verts: list[np.ndarray] = []
            faces: list[np.ndarray] = []
            for reg, lo, hi in pieces:
                if reg != region:
                    continue
                x1 = np.linspace(lo, hi, max(6, int(90 * (hi - lo) / (2 * span[0]))))
                f = -surface_x2(sc, controller, x1, self.channel)  # s(x1, 0)
                X1, X2 = np.meshgrid(x1, x2, indexing="ij")
                V = np.minimum(0.5 * (X2 + f[:, None]) ** 2, span[2])
                base = sum(v.shape[0] for v in verts)
                verts.append(np.column_stack([X1.ravel() * k[0], X2.ravel() * k[1], V.ravel() * k[2]]))
                ni, nj = X1.shape
                ii, jj = np.meshgrid(np.arange(ni - 1), np.arange(nj - 1), indexing="ij")
                a = (base + ii * nj + jj).ravel()
                faces.append(np.column_stack([a, a + nj, a + nj + 1]))
                faces.append(np.column_stack([a, a + nj + 1, a + 1]))
            old = self._sheets.pop(region, None)
            if old is not None:
                old.remove()
            if faces:
                colour = REGION_LINE_COLOURS[region] if by_region else "#4d4d4d"
                mesh = self._scene.add_mesh_simple(
                    f"/vdp/sheet{region}", np.vstack(verts).astype(np.float32), np.vstack(faces).astype(np.uint32),
                    color=hex_to_rgb(colour), opacity=0.45, side="double", material=MATERIAL,
                    cast_shadow=False, receive_shadow=False)
                if self._on_pick is not None:
                    mesh.on_click(self._clicked)
                self._sheets[region] = mesh
        x2s = surface_x2(sc, controller, x_all, self.channel)
        keep = np.abs(x2s) <= span[1]
        pts = np.column_stack([x_all * k[0], x2s * k[1], np.zeros_like(x_all)])[keep]
        self._scene.add_point_cloud("/vdp/zero_line", _dense(pts), (20, 20, 20), point_size=0.035,
                                    point_shape="circle", precision="float32")
        self._scene.add_grid("/vdp/floor", width=2 * self.HALF, height=2 * self.HALF, cell_size=self.HALF / 4,
                             plane="xy", cell_color=(220, 220, 220), section_color=(180, 180, 180),
                             position=(0.0, 0.0, -0.005))
        self._axes(span, k, controller)

    def _axes(self, span: np.ndarray, k: np.ndarray, controller: str) -> None:
        """Axis names and tick values in the state's own units, on the box's edges."""
        for h in self._labels:
            h.remove()
        self._labels = []
        h, add = self.HALF, self._scene.add_label
        x = law(controller)
        name = f"{x.label} {x.surface_eq}" if x.surface_family == "regions" else x.label
        self._labels += [
            add("/vdp/axis_x1", self._axis_names[0], position=(h + 0.3, -h, 0.0), anchor="center-center"),
            add("/vdp/axis_x2", self._axis_names[1], position=(-h, h + 0.3, 0.0), anchor="center-center"),
            add("/vdp/axis_v", f"V = s²/2 ({name} surface)", position=(-h, h, self.TOP + 0.3), anchor="bottom-center"),
        ]
        for i, v in enumerate(nice_ticks(-span[0], span[0])):
            self._labels.append(add(f"/vdp/tick_x1_{i}", _tick(v), position=(v * k[0], -h - 0.15, 0.0),
                                    anchor="top-center", font_size_mode="screen", font_screen_scale=0.8))
        for i, v in enumerate(nice_ticks(-span[1], span[1])):
            self._labels.append(add(f"/vdp/tick_x2_{i}", _tick(v), position=(-h - 0.15, v * k[1], 0.0),
                                    anchor="center-right", font_size_mode="screen", font_screen_scale=0.8))
        for i, v in enumerate(nice_ticks(0.0, span[2], 4)):
            self._labels.append(add(f"/vdp/tick_v_{i}", _tick(v), position=(-h, h, v * k[2]),
                                    anchor="center-right", font_size_mode="screen", font_screen_scale=0.8))
        z = np.linspace(0.0, self.TOP, 60)
        self._scene.add_point_cloud("/vdp/v_axis", np.column_stack([np.full(60, -h), np.full(60, h), z]).astype(np.float32),
                                    (90, 90, 90), point_size=0.02, point_shape="circle", precision="float32")

    def _clicked(self, event) -> None:
        hit = pick_on_valley(event.ray_origin, event.ray_direction, self._height, self.HALF, self.TOP)
        if hit is None or self._on_pick is None:
            return
        self._on_pick((hit[0] / self._k[0], hit[1] / self._k[1]))

    def _points(self, e1: np.ndarray, e2: np.ndarray, s: np.ndarray) -> np.ndarray:
        v = np.minimum(0.5 * s * s, self._v_top)
        return np.column_stack([e1, e2, v]) * self._k

    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None:
        span = self._scale(traces)
        ctrls = [tr.controller for tr in traces]
        controller = "nfntsmc" if "nfntsmc" in ctrls or not ctrls else ctrls[0]
        self._sheet(sc, span, controller)
        key = tuple(tr.label for tr in traces)
        if key != self._key:
            for r in self._runs:
                r["dot"].remove()
                r["path"].remove()
            self._runs = []
            for i in range(len(traces)):
                rgb = hex_to_rgb(run_colour(i))
                self._runs.append({
                    "rgb": rgb,
                    "dot": self._scene.add_icosphere(f"/vdp/dot{i}", radius=0.07, color=rgb, material=MATERIAL),
                    "path": self._scene.add_frame(f"/vdp/path{i}", show_axes=False),
                })
            self._key = key
        for r, tr in zip(self._runs, traces):
            # Each run at the height of its own V = s²/2 (on the valley for the surface drawn).
            c = self.channel
            p = self._points(tr["e1"][:, c], tr["e2"][:, c], tr["s"][:, c])
            n = int(np.argmin(np.all(np.isfinite(p), axis=1))) if not np.all(np.isfinite(p)) else p.shape[0]
            p = p[:max(n, 1)]
            r["path"] = self._scene.add_point_cloud(r["path"].name, _dense(p), r["rgb"], point_size=0.025,
                                                    point_shape="circle", precision="float32")
            r.update(t=tr.t[: p.shape[0]], p=p)

    def show(self, t: float) -> None:
        for r in self._runs:
            if "t" not in r or r["t"].size == 0:
                continue
            k = min(int(np.searchsorted(r["t"], t)), r["t"].size - 1)
            r["dot"].position = r["p"][k]

    def show_live(self, points: list[np.ndarray]) -> bool:
        """Live mode: run i's dot at the newest row of ``points[i]`` ((m, 3): e1, e2, s) and its path
        along them. Returns False, drawing nothing, when the newest point is well outside the drawn
        box: the caller then rescales with set_traces."""
        k = getattr(self, "_k", None)
        if k is None or len(points) > len(self._runs):
            return False
        span = np.array([self.HALF, self.HALF]) / k[:2]
        if any(np.any(np.abs(p[-1, :2]) > 1.5 * span) for p in points):
            return False
        for r, p in zip(self._runs, points):
            scaled = self._points(p[:, 0], p[:, 1], p[:, 2])
            r["dot"].position = scaled[-1]
            r["path"].points = scaled.astype(np.float32)
        return True

    def camera_pose(self, n_lanes: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        return (4.2, -5.4, 4.2), (0.0, 0.0, 0.4)

    def remove(self) -> None:
        self._root.remove()
