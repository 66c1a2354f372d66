"""The 3D views: the two-link arm (one lane per compared run, the desired motion as a ghost) and,
for the Van der Pol circuit, the trajectory in (x1, x2, s) on the sliding-variable sheet.

``set_traces`` rebuilds what depends on the simulation; ``show(t)`` only moves things and is
called by the playback loop many times a second, so it does no more than index arrays.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import viser

from ftsmc.core.plants import arm_points
from ftsmc.core.scenario import ArmParams, Scenario
from ftsmc.core.trace import Trace

from ftsmc.app.dashboard.views.phase import region_bounds
from ftsmc.app.dashboard.views.sampling import surface_x2
from ftsmc.app.dashboard.views.style import REGION_LINE_COLOURS, hex_to_rgb, run_colour

TRAIL_SECONDS = 0.6
#: Mesh material: the toon shader compiles in milliseconds under software WebGL, where the
#: standard (PBR) one blocks the page for seconds on its first frame (headless Chromium here).
MATERIAL = "toon3"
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
    def prepare(self, sc: Scenario) -> None: ...
    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None: ...
    def show(self, t: float) -> None: ...
    def remove(self) -> None: ...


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
            self._scene.add_cylinder(f"{root}/pedestal", radius=0.05, height=self.BASE_Z - 0.1, color=(120, 120, 120), material=MATERIAL,
                                     position=(0.0, 0.0, -self.BASE_Z / 2 - 0.05))
            self._scene.add_label(f"{root}/label", label, position=(0.0, 0.0, -self.BASE_Z + 0.15),
                                  anchor="bottom-center")
            ghost = _Links(self._scene, f"{root}/ghost", p, GHOST_RGB, 0.35, 0.03)
            arm = _Links(self._scene, f"{root}/arm", p, rgb, None, 0.04)
            self._lanes.append({"frame": frame, "arm": arm, "ghost": ghost, "rgb": rgb})
        self._scene.add_grid("/arm/floor", width=len(labels) * self.LANE + 1.0, height=4.0, cell_size=0.5,
                             position=((len(labels) - 1) * self.LANE / 2, 0.0, 0.0))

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


class VdpScene:
    """(x1, x2, s) space: the sheet s = x2 + f(x1) coloured by region, its zero line and the runs on it."""

    HALF = 2.0  # half-size of the display box; each axis is scaled into it

    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        self._root = scene.add_frame("/vdp", show_axes=False)
        self._runs: list[dict] = []
        self._sheets: dict[int, viser.MeshHandle] = {}
        self._key: tuple = ()

    @property
    def lane_count(self) -> int:
        return len(self._runs)

    def prepare(self, sc: Scenario) -> None:
        """The run markers before the first result (see ArmScene.prepare)."""
        self._scene.add_point_cloud("/vdp/zero_line", np.zeros((1, 3), np.float32), (20, 20, 20), point_size=0.03,
                                    point_shape="circle", precision="float32")

    def _scale(self, traces: list[Trace]) -> np.ndarray:
        e = np.vstack([np.column_stack([tr["e1"][:, 0], tr["e2"][:, 0], tr["s"][:, 0]]) for tr in traces])
        e = e[np.all(np.isfinite(e), axis=1)]
        span = np.maximum(np.abs(e).max(axis=0) if e.size else np.ones(3), [1.2, 0.5, 0.5])
        return span * 1.05

    def _sheet(self, sc: Scenario, span: np.ndarray) -> None:
        delta = sc.gain("delta", 0)
        k = self.HALF / span
        x2 = np.linspace(-span[1], span[1], 40)
        for region in range(3):
            verts, faces = [], []
            for reg, lo, hi in region_bounds(delta, -span[0], span[0]):
                if reg != region:
                    continue
                x1 = np.linspace(lo, hi, max(6, int(80 * (hi - lo) / (2 * span[0]))))
                f = -surface_x2(sc, "nfntsmc", x1)  # s(x1, 0)
                X1, X2 = np.meshgrid(x1, x2, indexing="ij")
                S = X2 + f[:, None]
                base = sum(v.shape[0] for v in verts)
                verts.append(np.column_stack([X1.ravel() * k[0], X2.ravel() * k[1], np.clip(S.ravel(), -span[2], span[2]) * k[2]]))
                ni, nj = X1.shape
                ok = np.abs(S) <= span[2]
                for i in range(ni - 1):
                    for j in range(nj - 1):
                        if ok[i, j] and ok[i + 1, j] and ok[i, j + 1] and ok[i + 1, j + 1]:
                            a, b, c, d = (base + i * nj + j, base + (i + 1) * nj + j, base + i * nj + j + 1,
                                          base + (i + 1) * nj + j + 1)
                            faces += [(a, b, d), (a, d, c)]
            old = self._sheets.pop(region, None)
            if old is not None:
                old.remove()
            if faces:
                self._sheets[region] = self._scene.add_mesh_simple(
                    f"/vdp/sheet{region}", np.vstack(verts).astype(np.float32), np.array(faces, dtype=np.uint32),
                    color=hex_to_rgb(REGION_LINE_COLOURS[region]), opacity=0.35, side="double", material=MATERIAL,
                    cast_shadow=False, receive_shadow=False)
        x1 = np.linspace(-span[0], span[0], 400)
        x2s = surface_x2(sc, "nfntsmc", x1)
        keep = np.abs(x2s) <= span[1]
        pts = np.column_stack([x1 * k[0], x2s * k[1], np.zeros_like(x1)])[keep]
        self._scene.add_point_cloud("/vdp/zero_line", _dense(pts), (20, 20, 20), point_size=0.03,
                                    point_shape="circle", precision="float32")
        self._scene.add_grid("/vdp/s0", width=2 * self.HALF, height=2 * self.HALF, cell_size=self.HALF / 4,
                             plane="xy", cell_color=(210, 210, 210), section_color=(170, 170, 170))
        for name, pos, text in (("x1", (self.HALF + 0.15, 0, 0), f"x1 (±{span[0]:.3g})"),
                                ("x2", (0, self.HALF + 0.15, 0), f"x2 (±{span[1]:.3g})"),
                                ("s", (0, 0, self.HALF + 0.15), f"s (±{span[2]:.3g})")):
            self._scene.add_label(f"/vdp/axis_{name}", text, position=pos, anchor="center-center")
        self._k = k

    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None:
        span = self._scale(traces)
        self._sheet(sc, span)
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
            p = np.column_stack([tr["e1"][:, 0], tr["e2"][:, 0], np.clip(tr["s"][:, 0], -span[2], span[2])]) * self._k
            n = int(np.argmin(np.all(np.isfinite(p), axis=1))) if not np.all(np.isfinite(p)) else p.shape[0]
            p = p[:max(n, 1)]
            r["path"] = self._scene.add_point_cloud(r["path"].name, _dense(p), r["rgb"], point_size=0.02,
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
        span = self.HALF / k
        if any(np.any(np.abs(p[-1, :2]) > 1.5 * span[:2]) for p in points):
            return False
        for r, p in zip(self._runs, points):
            scaled = np.column_stack([p[:, 0], p[:, 1], np.clip(p[:, 2], -span[2], span[2])]) * k
            r["dot"].position = scaled[-1]
            r["path"].points = scaled.astype(np.float32)
        return True

    def camera_pose(self, n_lanes: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        return (4.5, -5.0, 3.5), (0.0, 0.0, 0.0)

    def remove(self) -> None:
        self._root.remove()
