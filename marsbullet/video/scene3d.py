"""The 3-D view: a trace replayed into a fresh PyBullet world (DIRECT, software renderer).

A light replay scene rather than :class:`~marsbullet.bodies.physics.world.PhysicsWorld`: no
physics is stepped, so nothing needs collision shapes. The terrain is one textured mesh
through the cell-centre heights the trace stores (flat for grid traces), coloured by the same
hazard palette as the top view (a texture: one draw call; per-cell shapes would be thousands).
Rovers are primitive boxes placed with ``resetBasePositionAndOrientation`` from the trace;
rendering uses ER_TINY_RENDERER with shadows off.

Cameras: ``chase`` (behind a rover still in the mission, heading smoothed) or ``overview`` (the
whole map). The chase camera starts on robot 0; when the rover it follows is lost (tipped, fell
through the terrain, a ``lose`` fault: its mode is ``lost`` or it has a ``lost`` event) it
switches to the next one still in the mission, and when none is left it holds its last view.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import cv2
import numpy as np

from marsbullet.brain.events import EventKind
from marsbullet.video.top import (
    AA,
    FONT,
    PANEL_BG,
    TEXT,
    TraceClock,
    hazard_image,
    positions,
    robot_rgb,
)
from marsbullet.video.trace import MODES, Trace

MAX_MESH_SIDE = 48  # vertices per side: the tiny renderer's cost grows with triangles
TEXTURE_PX = 8  # texture pixels per cell (nearest-neighbour: sharp cell edges)
SKY = (118, 96, 88)  # dusty Martian sky (RGB)


def _quat_nlerp(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    if float(np.dot(a, b)) < 0:
        b = -b
    q = (1 - w) * a + w * b
    n = float(np.linalg.norm(q))
    return q / n if n > 0 else np.array([0.0, 0.0, 0.0, 1.0])


class ReplayScene:
    """Frames of ``trace`` at ``size`` (W, H) from a PyBullet replay scene."""

    def __init__(self, trace: Trace, size: tuple[int, int] = (320, 240), camera: str = "chase"):
        from marsbullet.core.stdio import c_stdout_to_stderr as _stdout_to_stderr
        from marsbullet.core.stdio import pybullet_import

        with pybullet_import():  # its build banner: stderr, or nowhere in a sweep worker
            import pybullet
            from pybullet_utils.bullet_client import BulletClient

        if camera not in ("chase", "overview"):
            raise ValueError(f"camera must be chase or overview, got {camera!r}")
        self.trace, self.size, self.camera = trace, size, camera
        self.pb = pybullet
        with _stdout_to_stderr():
            self.client = BulletClient(pybullet.DIRECT)
        self.clock = TraceClock(trace)
        hdr = trace.header
        self.rows, self.cols = trace.shape
        self.physics = hdr["body"] == "physics"
        # world metres per trace unit and per cell (grid traces: one metre per cell)
        self.cell = float(hdr["cell_size"]) if hdr["units"] == "m" else 1.0
        self.unit = 1.0 if hdr["units"] == "m" else self.cell
        if "heights" in trace:
            self.heights = trace["heights"].astype(np.float64)
        else:
            self.heights = np.zeros((self.rows, self.cols))
        self._tmp = tempfile.TemporaryDirectory(prefix="marsbullet-3d-")
        self._terrain()
        size_m = hdr.get("rover_size") or [0.6 * self.cell, 0.45 * self.cell, 0.35 * self.cell]
        # Markers at least a third of a cell long so rovers stay visible on big maps.
        scale = max(1.0, 0.35 * self.cell / max(size_m[0], 1e-6)) if not self.physics else 1.0
        self.rover_size = [s * scale for s in size_m]
        self.rovers = [self._rover(k) for k in range(trace.n_robots)]
        self._stations()
        self._yaw_cam: float | None = None
        self._lost_at = self._loss_ticks()
        self.followed: int | None = 0  # the rover the chase camera follows (None: none left)
        self.target: list[float] | None = None  # where the chase camera looks [m]
        self._view_matrix: list[float] | None = None  # the last chase view (held when none is)
        w, h = size
        self.proj = self.client.computeProjectionMatrixFOV(
            fov=55.0, aspect=w / h, nearVal=0.05, farVal=4.0 * max(self.rows, self.cols) * self.cell
        )

    # ------------------------------------------------------------------ scene
    def _terrain(self) -> None:
        c = self.client
        step = max(1, math.ceil(max(self.rows, self.cols) / MAX_MESH_SIDE))
        xs = np.unique(np.r_[np.arange(0, self.cols, step), self.cols - 1])
        ys = np.unique(np.r_[np.arange(0, self.rows, step), self.rows - 1])
        # the outer vertices sit on the map edge, the inner ones at cell centres
        wx = (xs + 0.5) * self.cell
        wy = (ys + 0.5) * self.cell
        wx[0], wx[-1] = 0.0, self.cols * self.cell
        wy[0], wy[-1] = 0.0, self.rows * self.cell
        gx, gy = np.meshgrid(wx, wy)
        gz = self.heights[np.ix_(ys, xs)]
        verts = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3)
        uvs = np.stack(
            [gx / (self.cols * self.cell), gy / (self.rows * self.cell)], axis=-1
        ).reshape(-1, 2)
        nx, ny = xs.size, ys.size
        idx = np.arange(nx * ny).reshape(ny, nx)
        a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
        d, e = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
        tris = np.stack([a, b, e, a, e, d], axis=-1).reshape(-1)
        dzdx = np.gradient(gz, wx, axis=1) if nx > 1 else np.zeros_like(gz)
        dzdy = np.gradient(gz, wy, axis=0) if ny > 1 else np.zeros_like(gz)
        normals = np.stack([-dzdx, -dzdy, np.ones_like(gz)], axis=-1).reshape(-1, 3)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        vs = c.createVisualShape(
            self.pb.GEOM_MESH,
            vertices=verts.tolist(),
            indices=tris.astype(int).tolist(),
            uvs=uvs.tolist(),
            normals=normals.tolist(),
            rgbaColor=[1, 1, 1, 1],
            specularColor=[0, 0, 0],
        )
        self.terrain = c.createMultiBody(0, -1, vs)
        # texture row 0 is v = 0 in the tiny renderer's lookup: image rows run with y
        tex = hazard_image(self.trace["hazard"])
        tex = cv2.resize(
            tex,
            (self.cols * TEXTURE_PX, self.rows * TEXTURE_PX),
            interpolation=cv2.INTER_NEAREST,
        )
        path = Path(self._tmp.name) / "terrain.png"
        cv2.imwrite(str(path), tex[..., ::-1])
        tid = c.loadTexture(str(path))
        c.changeVisualShape(self.terrain, -1, textureUniqueId=tid)

    def _rover(self, k: int) -> int:
        c = self.client
        length, width, height = self.rover_size
        col = [v / 255 for v in robot_rgb(k)] + [1.0]
        vs = c.createVisualShapeArray(
            shapeTypes=[self.pb.GEOM_BOX, self.pb.GEOM_BOX],
            halfExtents=[
                [length / 2, width / 2, height / 2],
                [length * 0.08, length * 0.08, height * 0.9],
            ],
            rgbaColors=[col, [0.15, 0.15, 0.15, 1.0]],
            visualFramePositions=[[0, 0, height / 2], [length * 0.3, 0, height * 1.4]],
        )
        return c.createMultiBody(0, -1, vs, basePosition=[0, 0, -100])

    def _stations(self) -> None:
        hdr = self.trace.header
        c = self.client
        base = hdr.get("base")
        if base is not None:
            x, y = (base[0] + 0.5) * self.cell, (base[1] + 0.5) * self.cell
            z = float(self.heights[base[1], base[0]])
            s = 0.15 * self.cell  # a mast about the rovers' size, not a tower
            vs = c.createVisualShape(
                self.pb.GEOM_BOX, halfExtents=[s, s, 2 * s], rgbaColor=[0.95, 0.95, 0.95, 1]
            )
            c.createMultiBody(0, -1, vs, basePosition=[x, y, z + 2 * s])
        self.devils = []
        if hdr["mission"] == "anomaly":
            r = 1.5 * self.cell
            for _ in hdr["field"]["devils"]:
                vs = c.createVisualShape(
                    self.pb.GEOM_CYLINDER, radius=r, length=12 * r, rgbaColor=[0.8, 0.6, 0.4, 1]
                )
                self.devils.append(c.createMultiBody(0, -1, vs, basePosition=[0, 0, -500]))

    # ------------------------------------------------------------------ frames
    def _place(self, i: int, w: float) -> np.ndarray:
        tr, c = self.trace, self.client
        pos = positions(tr, i, w) * self.unit
        if not self.physics:  # grid: on the ground at the cell centre
            cx = np.clip((pos[:, 0] / self.cell).astype(int), 0, self.cols - 1)
            cy = np.clip((pos[:, 1] / self.cell).astype(int), 0, self.rows - 1)
            pos[:, 2] = self.heights[cy, cx]
        for k, body in enumerate(self.rovers):
            if "quat" in tr:
                q0 = tr["quat"][i, k].astype(np.float64)
                q1 = tr["quat"][min(i + 1, tr["quat"].shape[0] - 1), k].astype(np.float64)
                q = _quat_nlerp(q0, q1, w)
            else:
                q = np.array([0.0, 0.0, 0.0, 1.0])
            c.resetBasePositionAndOrientation(body, pos[k].tolist(), q.tolist())
        for j, body in enumerate(self.devils):
            d = tr["devil_pos"][i, j]
            xyz = [-1e3, -1e3, -500.0] if np.isnan(d[0]) else [float(d[0]), float(d[1]), 0.0]
            c.resetBasePositionAndOrientation(body, xyz, [0, 0, 0, 1])
        return pos

    def _loss_ticks(self) -> np.ndarray:
        """Per robot, the first tick it is out of the mission (a ``lost`` event, or its first
        sample in mode ``lost``); a large number for robots never lost."""
        tr = self.trace
        never = np.iinfo(np.int64).max
        out = np.full(tr.n_robots, never, np.int64)
        for e in tr.events():
            if e.kind is EventKind.LOST:
                out[e.robot] = min(out[e.robot], e.tick)
        modes = tr.header.get("modes", list(MODES))
        if "mode" in tr and "lost" in modes:
            lost = tr["mode"] == modes.index("lost")
            for k in np.flatnonzero(lost.any(axis=0)):
                out[k] = min(out[k], int(tr["tick"][int(np.argmax(lost[:, k]))]))
        return out

    def in_mission(self, i: int) -> np.ndarray:
        """Which robots are still in the mission at sample ``i``."""
        return self._lost_at > int(self.trace["tick"][i])

    def follow(self, i: int) -> int | None:
        """The rover the chase camera follows at sample ``i``: the one it followed while it is
        in the mission, else the next one that is (in robot order, wrapping), else None."""
        active = self.in_mission(i)
        current = self.followed
        if current is not None and active[current]:
            return current
        n = self.trace.n_robots
        start = 0 if current is None else current + 1
        for k in (start + j for j in range(n)):
            if active[k % n]:
                return k % n
        return None

    def _view(self, i: int, w: float, pos: np.ndarray) -> list[float]:
        c = self.client
        extent = max(self.rows, self.cols) * self.cell
        if self.camera == "overview":
            target = [self.cols * self.cell / 2, self.rows * self.cell / 2, 0.0]
            return c.computeViewMatrixFromYawPitchRoll(target, 0.9 * extent, 0.0, -55.0, 0.0, 2)
        k = self.follow(i)
        if k is None and self._view_matrix is not None:
            self.followed = None
            return self._view_matrix  # every rover lost: hold the last view
        if k is None:  # lost from the first sample on: look at robot 0 where it lies
            k = 0
        self.followed = k
        yaw = float(self.trace["yaw"][i, k]) if self.physics else math.pi / 2
        if self._yaw_cam is None:
            self._yaw_cam = yaw
        # follow the heading through a low-pass filter: turns on the spot would whip it round
        diff = (yaw - self._yaw_cam + math.pi) % (2 * math.pi) - math.pi
        self._yaw_cam += 0.15 * diff
        dist = max(12 * self.rover_size[0], 3.0 * self.cell)
        self.target = pos[k].tolist()
        self._view_matrix = c.computeViewMatrixFromYawPitchRoll(
            self.target, dist, math.degrees(self._yaw_cam) - 90.0, -28.0, 0.0, 2
        )
        return self._view_matrix

    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (H, W, 3) uint8 at trace time ``t``."""
        i, w = self.clock.locate(t)
        pos = self._place(i, w)
        view = self._view(i, w, pos)
        width, height = self.size
        _, _, rgba, _, _ = self.client.getCameraImage(
            width,
            height,
            view,
            self.proj,
            shadow=0,
            lightDirection=[0.4, 0.3, 1.0],
            renderer=self.pb.ER_TINY_RENDERER,
            flags=self.pb.ER_NO_SEGMENTATION_MASK,
        )
        img = np.ascontiguousarray(np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3])
        img[(img == 255).all(axis=-1)] = SKY  # the renderer clears to white; nothing else is
        if self.camera == "chase" and (self.trace.n_robots > 1 or self.followed is None):
            self._caption(img)
        return img

    def _caption(self, img: np.ndarray) -> None:
        # which rover the camera is behind: it changes when one is lost
        k = self.followed
        text = "all rovers lost" if k is None else f"following R{k}"
        (w, _), _ = cv2.getTextSize(text, FONT, 0.4, 1)
        x = 8 if k is None else 20
        cv2.rectangle(img, (0, 0), (x + w + 6, 21), PANEL_BG, -1)  # legible on sky or ground
        if k is not None:
            cv2.circle(img, (10, 10), 5, robot_rgb(k), -1, AA)  # the rover's colour, as on the map
        cv2.putText(img, text, (x, 15), FONT, 0.4, TEXT, 1, AA)

    def close(self) -> None:
        try:
            self.client.disconnect()
        except Exception:  # already gone (interpreter shutdown)
            pass
        self._tmp.cleanup()

    def __del__(self) -> None:
        self.close()
