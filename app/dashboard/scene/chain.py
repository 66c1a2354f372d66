"""The 3D view of a plug-in plant that draws itself: its kinematic chain (core/plant_types.py's
``PlantType.chain``), one lane per compared run, the desired motion as a grey ghost.

The chain is evaluated once per trace in :meth:`ChainScene.set_traces` (every recorded sample);
``show(t)`` only indexes those arrays, as the arm's scene does.
"""

from __future__ import annotations

import numpy as np
import viser

from ftsmc.app.views.style import hex_to_rgb, run_colour
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import PlantType
from ftsmc.core.trace import Trace

from .views import GHOST_RGB, MATERIAL, TRAIL_SECONDS, _dense, _lighter

__all__ = ["ChainScene"]


def chain_points(t: PlantType, q: np.ndarray, params: object) -> np.ndarray:
    """The declared chain at positions ``q`` (n, channels): points (n, k, 3), checked for shape."""
    assert t.chain is not None
    pts = np.asarray(t.chain(np.asarray(q, dtype=np.float64).reshape(-1, t.channels), params), dtype=np.float64)
    if pts.ndim != 3 or pts.shape[0] != q.shape[0] or pts.shape[2] != 3 or pts.shape[1] < 2:
        raise ValueError(f"plant {t.kind!r}: chain returned shape {pts.shape}; expected (n, k >= 2, 3) for n = "
                         f"{q.shape[0]} positions")
    return pts


class ChainScene:
    """One lane per run, side by side: the chain's joints as spheres joined by segments."""

    def __init__(self, scene: viser.SceneApi, plant: PlantType, params: object) -> None:
        self._scene = scene
        self._t = plant
        self.kind = plant.kind
        self._params = params
        self._root = scene.add_frame("/chain", show_axes=False)
        self._lanes: list[dict] = []
        self._key: tuple = ()
        # lanes apart by twice the reach at the default state (and at least 1 m)
        rest = chain_points(plant, np.array([plant.x0[: plant.channels]]), params)[0]
        self.LANE = max(1.0, 2.2 * float(np.max(np.linalg.norm(rest - rest[0], axis=1))))

    @property
    def lane_count(self) -> int:
        return len(self._lanes)

    def _build(self, labels: tuple[str, ...], k: int) -> None:
        for lane in self._lanes:
            lane["frame"].remove()
        self._lanes = []
        for i, label in enumerate(labels):
            root = f"/chain/lane{i}"
            rgb = hex_to_rgb(run_colour(i))
            frame = self._scene.add_frame(root, show_axes=False, position=(i * self.LANE, 0.0, 0.0))
            self._scene.add_label(f"{root}/label", label, position=(0.0, 0.0, -0.6 * self.LANE), anchor="top-center")
            joints = [self._scene.add_icosphere(f"{root}/j{n}", radius=0.025 * self.LANE, color=rgb, material=MATERIAL)
                      for n in range(k)]
            # links as dense points, as the other scenes draw paths (cheap under software WebGL)
            size = 0.02 * self.LANE
            links = self._scene.add_point_cloud(f"{root}/links", np.zeros((1, 3), np.float32), rgb, point_size=size,
                                                point_shape="circle", precision="float32")
            ghost = self._scene.add_point_cloud(f"{root}/ghost", np.zeros((1, 3), np.float32), GHOST_RGB,
                                                point_size=0.6 * size, point_shape="circle", precision="float32")
            self._lanes.append({"frame": frame, "joints": joints, "links": links, "ghost": ghost, "rgb": rgb})

    def prepare(self, sc: Scenario) -> None:
        """The lanes at the runs' initial states, before the first result."""
        nc = self._t.channels
        pts = [chain_points(self._t, np.array([r.x0[:nc]]), sc.plant.params)[0] for r in sc.runs]
        labels = tuple(r.label for r in sc.runs)
        self._build(labels, pts[0].shape[0] if pts else 2)
        self._key = (labels, pts[0].shape[0] if pts else 2)
        for lane, p in zip(self._lanes, pts):
            self._pose(lane, p, p)

    @staticmethod
    def _segments(p: np.ndarray, n: int = 40) -> np.ndarray:
        """Points along each link of the chain ``p`` (k, 3)."""
        f = np.linspace(0.0, 1.0, n)[None, :, None]
        return (p[:-1, None, :] + f * (p[1:, None, :] - p[:-1, None, :])).reshape(-1, 3).astype(np.float32)

    def _pose(self, lane: dict, p: np.ndarray, ghost: np.ndarray) -> None:
        for handle, point in zip(lane["joints"], p):
            handle.position = tuple(float(v) for v in point)
        lane["links"].points = self._segments(p)
        lane["ghost"].points = self._segments(ghost)

    def set_traces(self, sc: Scenario, traces: list[Trace]) -> None:
        nc = self._t.channels
        chains = [chain_points(self._t, tr["x1"][:, :nc], sc.plant.params) for tr in traces]
        ghosts = [chain_points(self._t, tr["xd1"][:, :nc], sc.plant.params) for tr in traces]
        k = chains[0].shape[1] if chains else 2
        key = (tuple(tr.label for tr in traces), k)
        if key != self._key:
            self._build(key[0], k)
            self._key = key
        for i, (lane, tr, pts, gh) in enumerate(zip(self._lanes, traces, chains, ghosts)):
            good = np.all(np.isfinite(pts.reshape(pts.shape[0], -1)), axis=1)
            n = int(np.argmin(good)) if not np.all(good) else pts.shape[0]
            lane.update(t=tr.t[:max(n, 1)], p=pts[:max(n, 1)], g=gh[:max(n, 1)])
            tip = lane["p"][:, -1, :]
            self._scene.add_point_cloud(f"/chain/lane{i}/path", _dense(tip), _lighter(lane["rgb"]), point_size=0.012,
                                        point_shape="circle", precision="float32")
            lane["trail"] = self._scene.add_point_cloud(f"/chain/lane{i}/trail", tip[:1].astype(np.float32), lane["rgb"],
                                                        point_size=0.03, point_shape="circle", precision="float32")
            dt = tr.t[1] - tr.t[0] if tr.t.size > 1 else 1.0
            lane["trail_n"] = max(2, int(TRAIL_SECONDS / dt))

    def show(self, t: float) -> None:
        for lane in self._lanes:
            if "trail_n" not in lane:
                continue
            k = min(int(np.searchsorted(lane["t"], t)), lane["t"].size - 1)
            self._pose(lane, lane["p"][k], lane["g"][k])
            a = max(0, k - lane["trail_n"])
            lane["trail"].points = lane["p"][a:k + 1:max(1, (k - a) // 80), -1, :].astype(np.float32)

    def show_live(self, q: list[np.ndarray], qd: list[np.ndarray]) -> None:
        """Live mode: lane i's chain at the newest row of ``q[i]`` (recent positions, (m, channels)),
        its ghost at ``qd[i]`` and its trail along the recent tip positions."""
        nc = self._t.channels
        for lane, qi, qdi in zip(self._lanes, q, qd):
            if "trail" not in lane:
                continue
            pts = chain_points(self._t, np.asarray(qi)[:, :nc], self._params)
            ghost = chain_points(self._t, np.asarray(qdi).reshape(1, -1)[:, :nc], self._params)[0]
            self._pose(lane, pts[-1], ghost)
            lane["trail"].points = pts[:, -1, :].astype(np.float32)

    def camera_pose(self, n_lanes: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        mid = (n_lanes - 1) * self.LANE / 2
        return (mid + 0.2 * self.LANE, -(1.0 + 0.8 * n_lanes) * self.LANE, 0.3 * self.LANE), (mid, 0.0, -0.2 * self.LANE)

    def remove(self) -> None:
        self._root.remove()
