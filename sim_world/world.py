"""The pybullet world: a house, its fruit and the robot, owned by one BulletClient.

Use it as a context manager::

    with World(load_scenario()) as world:
        world.robot.drive(0.3, 0.0)
        world.step_seconds(1.0)
        frame = world.robot.camera()

``world.robot`` is the only thing the executive may hold. Everything else here (the true
robot pose, which body is which fruit, segmentation) is ground truth for scoring, tests
and pictures.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim_world._pybullet import bullet_client, pybullet
from sim_world._quiet import quiet_c_output
from sim_world.config import WorldConfig
from sim_world.fruit import FruitAsset, fruit_asset
from sim_world.house import Box2D
from sim_world.house_file import clearance_grid
from sim_world.robot import PybulletRobot, robot_urdf_path
from sim_world.scenario import ROBOT_RADIUS_M, FaultSpec, ObstacleSpec, PlacedObject, Scenario

WALL_RGB = (0.93, 0.91, 0.86)
OBSTACLE_RGB = (0.55, 0.42, 0.32)
FRUIT_MASS_KG = {"apple": 0.17, "orange": 0.18, "banana": 0.12}
CONTACT_GAP_STEPS = 5
"""Calls of step() (a control tick each in a mission) a contact may lapse and still count as
the same collision."""


@dataclass(frozen=True)
class WorldObject:
    """A fruit in the world (ground truth).

    Attributes:
        placed: Its pose and identity from the scenario.
        asset: Its generated mesh and texture.
        body: pybullet body id.
        centre_z_m: Height of its centre where it was placed.
        dynamic: It was lifted, so it moves (its pose is pybullet's, not ``placed``).
    """

    placed: PlacedObject
    asset: FruitAsset
    body: int
    centre_z_m: float
    dynamic: bool = False


@dataclass(frozen=True)
class Lighting:
    """TinyRenderer lighting for every camera render."""

    direction: tuple[float, float, float] = (0.4, -0.3, 1.0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.55
    diffuse: float = 0.5
    specular: float = 0.05

    @staticmethod
    def random(rng: np.random.Generator) -> Lighting:
        """Domain randomisation: direction, tint and strength from the seed."""
        az = rng.uniform(0, 2 * math.pi)
        el = rng.uniform(math.radians(35), math.radians(80))
        tint = 1.0 - rng.uniform(0, 0.15, size=3)
        return Lighting(
            direction=(math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)),
            colour=(float(tint[0]), float(tint[1]), float(tint[2])),
            ambient=float(rng.uniform(0.4, 0.7)),
            diffuse=float(rng.uniform(0.3, 0.6)),
            specular=float(rng.uniform(0.0, 0.15)),
        )


class World:
    """A headless (or GUI) pybullet world built from a scenario.

    Args:
        scenario: What to build.
        config: Simulation and robot settings.
        cache_dir: Where generated fruit assets are cached (default: the user cache).

    Raises:
        ValueError: On bad configuration.
    """

    def __init__(
        self, scenario: Scenario, config: WorldConfig | None = None, cache_dir: Path | None = None
    ) -> None:
        self.scenario = scenario
        self.config = config or WorldConfig()
        self.layout = scenario.layout
        mode = pybullet.GUI if self.config.gui else pybullet.DIRECT
        with quiet_c_output():
            self._p = bullet_client.BulletClient(connection_mode=mode)
        self._steps = 0
        rng = np.random.default_rng([scenario.seed, 202])
        self._colour_rng = np.random.default_rng([scenario.seed, 203])
        self.lighting = Lighting.random(rng) if scenario.randomise_lighting else Lighting()
        self.objects: tuple[WorldObject, ...] = ()
        self.fault_log: list[dict[str, Any]] = []
        """Each fault as it fired and as it ended, in order (the run's events record them)."""
        self._fired: set[int] = set()
        self._ended: set[int] = set()
        self.path_length_m = 0.0
        """Driven distance of the robot's centre (ground truth; moves by a fault excluded)."""
        self.collisions = 0
        """Separate contacts of the robot with walls, furniture or obstacles (ground truth)."""
        self._last_xy: tuple[float, float] | None = None
        self._touching: dict[int, int] = {}  # solid body -> steps since it was last touched
        try:
            self._build(cache_dir)
            self.robot = self._spawn_robot(np.random.default_rng([scenario.seed, 204]))
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ lifecycle

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the client (safe to call twice)."""
        if getattr(self, "_p", None) is not None:
            try:
                self._p.disconnect()
            except pybullet.error:
                pass
            self._p = None

    @property
    def client(self) -> Any:
        """The BulletClient (for world-side code: pictures, dataset rendering)."""
        return self._p

    # ------------------------------------------------------------------ time

    @property
    def dt_s(self) -> float:
        """Physics step in seconds."""
        return 1.0 / self.config.physics_hz

    @property
    def time_s(self) -> float:
        """Simulated time in seconds."""
        return self._steps * self.dt_s

    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` steps, integrate the odometry, then fire what is due."""
        for _ in range(n):
            self._p.stepSimulation()
            self._steps += 1
        self.robot.integrate_odometry()
        self._suction()
        self._measure()
        if self.scenario.faults:
            self._apply_faults()

    def _measure(self) -> None:
        """Add the driven distance since the last step and count contacts that began."""
        x, y, _ = self.robot_pose()
        if self._last_xy is not None:
            self.path_length_m += math.dist(self._last_xy, (x, y))
        self._last_xy = (x, y)
        arm = self.robot.arm.links  # the base's contacts count, not the arm's on a table
        now = {int(c[2]) for c in self._p.getContactPoints(bodyA=self.robot.body)
               if int(c[2]) in self._solid and int(c[3]) not in arm}
        # A contact that flickers off for under CONTACT_GAP_STEPS steps is still the same one.
        self.collisions += sum(1 for b in now if b not in self._touching)
        lapsed = {b: n + 1 for b, n in self._touching.items() if b not in now}
        self._touching = {b: 0 for b in now} | {
            b: n for b, n in lapsed.items() if n < CONTACT_GAP_STEPS}

    def _suction(self) -> None:
        """The cup seals on a fruit it touches while the suction is on; a strained seal breaks."""
        arm = self.robot.arm
        if arm.held is not None:
            if arm.seal_force_n() > arm.config.seal_n:
                index = self.held_index()
                arm.release()
                self.fault_log.append({"fault": "seal broke", "object": index,
                                       "at_s": round(self.time_s, 3)})
            return
        if not arm.suction_on:
            return
        body = arm.touched({o.body for o in self.objects})
        if body is not None:
            arm.attach(self._loose(body))

    def _loose(self, body: int) -> int:
        """Make a resting fruit a dynamic body where it is, so that it can be lifted.

        A fruit stands as a static body with its exact mesh (the lidar sees the banana's
        curve); lifted, it is a dynamic one with the mesh's convex hull, of the same pose.
        """
        index = next(i for i, o in enumerate(self.objects) if o.body == body)
        obj = self.objects[index]
        if obj.dynamic:
            return body
        p = self._p
        pos, orn = p.getBasePositionAndOrientation(body)
        mesh = str(obj.asset.mesh_path)
        col = p.createCollisionShape(pybullet.GEOM_MESH, fileName=mesh)
        vis = p.createVisualShape(pybullet.GEOM_MESH, fileName=mesh)
        loose = int(p.createMultiBody(FRUIT_MASS_KG[obj.placed.kind], col, vis, pos, orn))
        p.changeVisualShape(loose, -1, textureUniqueId=p.loadTexture(str(obj.asset.texture_path)),
                            rgbaColor=[1, 1, 1, 1])
        p.changeDynamics(loose, -1, lateralFriction=0.8, rollingFriction=0.001,
                         spinningFriction=0.001)
        p.removeBody(body)
        moved = dataclasses.replace(obj, body=loose, dynamic=True)
        self.objects = (*self.objects[:index], moved, *self.objects[index + 1:])
        return loose

    def held_index(self) -> int | None:
        """Index of the fruit the cup holds, or None (ground truth)."""
        held = self.robot.arm.held
        if held is None:
            return None
        return next((o.placed.index for o in self.objects if o.body == held[0]), None)

    def object_xyz(self, index: int) -> tuple[float, float, float]:
        """Where a fruit's centre is now (ground truth; a lifted fruit moves)."""
        obj = next(o for o in self.objects if o.placed.index == index)
        if not obj.dynamic:
            return obj.placed.x_m, obj.placed.y_m, obj.centre_z_m
        pos = self._p.getBasePositionAndOrientation(obj.body)[0]
        return float(pos[0]), float(pos[1]), float(pos[2])

    # ------------------------------------------------------------------ faults

    def _apply_faults(self) -> None:
        """Fire the scenario's faults that are due, and set the lasting ones' effects."""
        now = self.time_s
        faults = self.scenario.faults
        for i, fault in enumerate(faults):
            if i not in self._fired and now >= fault.at_s:
                self._fired.add(i)
                self.fault_log.append({"fault": fault.kind, "index": i, "at_s": round(now, 3),
                                       **self._fire(fault)})
            elif (i in self._fired and i not in self._ended and fault.duration_s > 0
                  and not fault.active(now)):
                self._ended.add(i)
                self.fault_log.append({"fault": fault.kind, "index": i, "ended_s": round(now, 3)})
        robot = self.robot
        robot.scan_loss = max((f.rate for f in faults if f.kind == "scan_dropout"
                               and f.active(now)), default=0.0)
        robot.frame_loss = max((f.rate for f in faults if f.kind == "camera_dropout"
                                and f.active(now)), default=0.0)
        slip = next((f.factor for f in faults if f.kind == "wheel_slip" and f.active(now)), 1.0)
        if slip != robot.slip_factor:
            robot.set_slip(slip)

    def _fire(self, fault: FaultSpec) -> dict[str, Any]:
        """Do what a fault does at once; returns what to log of it."""
        if fault.kind in ("kidnap", "bump"):
            x, y, yaw = self.robot_pose()
            fx, fy = self._free_along((x, y), (x + fault.dx_m, y + fault.dy_m))
            yaw2 = yaw + math.radians(fault.dyaw_deg)
            self.set_robot_pose(fx, fy, yaw2)
            adjusted = math.dist((fx, fy), (x + fault.dx_m, y + fault.dy_m)) > 1e-6
            return {"from": [round(x, 3), round(y, 3)], "to": [round(fx, 3), round(fy, 3),
                                                               round(math.degrees(yaw2), 1)],
                    "adjusted": adjusted}
        if fault.kind == "move_object":
            assert fault.object is not None and fault.position is not None
            return self._move_object(fault.object, fault.position)
        return {"duration_s": fault.duration_s,
                **({"factor": fault.factor} if fault.kind == "wheel_slip" else
                   {"rate": fault.rate})}

    def _move_object(self, index: int, xy: tuple[float, float]) -> dict[str, Any]:
        """Put a fruit on the floor at ``xy`` (its ground truth follows)."""
        obj = self.objects[index]
        centre_z = obj.asset.half_extents_m[2]
        _, orn = self._p.getBasePositionAndOrientation(obj.body)
        self._p.resetBasePositionAndOrientation(obj.body, [xy[0], xy[1], centre_z], orn)
        placed = dataclasses.replace(obj.placed, x_m=float(xy[0]), y_m=float(xy[1]),
                                     base_z_m=0.0, support="floor", support_name=None)
        moved = dataclasses.replace(obj, placed=placed, centre_z_m=centre_z)
        self.objects = (*self.objects[:index], moved, *self.objects[index + 1:])
        return {"object": index, "to": [round(xy[0], 3), round(xy[1], 3)]}

    def free_for_robot(self, x_m: float, y_m: float) -> bool:
        """Whether the robot's footprint at (x, y) is clear of walls, furniture, obstacles."""
        if not self.layout.extent.contains(x_m, y_m, margin_m=ROBOT_RADIUS_M):
            return False
        if self.layout.obstacle_clearance_m(x_m, y_m) < ROBOT_RADIUS_M:
            return False
        return all(_box_distance_m(o, x_m, y_m) >= ROBOT_RADIUS_M
                   for o in self.scenario.obstacles)

    def free_cells(self, resolution_m: float
                   ) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`free_for_robot` on a grid over the house (ground truth).

        Returns the (rows, cols) mask and each cell's centre x and y.
        """
        clear = clearance_grid(self.layout.extent, self.layout.walls, self.layout.furniture,
                               resolution_m)
        free = clear.distance >= ROBOT_RADIUS_M
        for o in self.scenario.obstacles:
            free &= _box_distance_m(o, clear.xs, clear.ys) >= ROBOT_RADIUS_M
        return free, clear.xs, clear.ys

    def _free_along(self, start: tuple[float, float], end: tuple[float, float]
                    ) -> tuple[float, float]:
        """The free pose nearest ``end`` on the way from ``start`` (start if none is)."""
        for share in np.linspace(1.0, 0.0, 41):
            x = start[0] + share * (end[0] - start[0])
            y = start[1] + share * (end[1] - start[1])
            if self.free_for_robot(float(x), float(y)):
                return float(x), float(y)
        return start

    def step_seconds(self, duration_s: float) -> None:
        """Advance physics by a duration (rounded to whole steps)."""
        self.step(max(0, round(duration_s * self.config.physics_hz)))

    # ------------------------------------------------------------------ ground truth

    def robot_pose(self) -> tuple[float, float, float]:
        """True (x m, y m, yaw rad) of base_link. Ground truth: not for the executive."""
        # pybullet reports the base's centre of mass; base_link's frame is offset from it.
        com_pos, com_orn = self._p.getBasePositionAndOrientation(self.robot.body)
        inv_pos, inv_orn = self._p.invertTransform(*self._base_inertial)
        pos, orn = self._p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
        yaw = self._p.getEulerFromQuaternion(orn)[2]
        return float(pos[0]), float(pos[1]), float(yaw)

    def link_pose(self, link_name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """True world position and quaternion of a robot link, by URDF name (ground truth)."""
        return self.robot.link_pose(link_name)

    def set_robot_pose(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """Teleport the robot (tests, kidnapping). The odometry is not told."""
        quat = self._p.getQuaternionFromEuler((0.0, 0.0, yaw_rad))
        # Place base_link's frame on the floor; pybullet takes the centre of mass's pose.
        com_pos, com_orn = self._p.multiplyTransforms((x_m, y_m, 0.0), quat, *self._base_inertial)
        self._p.resetBasePositionAndOrientation(self.robot.body, com_pos, com_orn)
        self._p.resetBaseVelocity(self.robot.body, (0, 0, 0), (0, 0, 0))
        self._last_xy = (x_m, y_m)  # a teleport is not driven

    def ground_truth_frame(self, zoom: float = 1.0) -> tuple[NDArray[np.uint8], NDArray[np.int32]]:
        """The robot's camera image and a per-pixel object index (-1: not a fruit)."""
        rgb, _, seg = self.robot.render(zoom, segmentation=True)
        body_to_index = {o.body: o.placed.index for o in self.objects}
        ids = np.full(seg.shape, -1, dtype=np.int32)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        for b, index in body_to_index.items():
            ids[body == b] = index
        return rgb, ids

    def fruit_boxes(self, zoom: float = 1.0, min_pixels: int = 40
                    ) -> tuple[NDArray[np.uint8], dict[int, tuple[int, int, int, int]]]:
        """The camera image and each visible fruit's bounding box (x, y, w, h) by index.

        Ground truth for scoring (the segmentation buffer); a fruit covering fewer than
        ``min_pixels`` pixels counts as not visible.
        """
        rgb, ids = self.ground_truth_frame(zoom)
        boxes = {}
        for obj in self.objects:
            rows, cols = np.nonzero(ids == obj.placed.index)
            if len(rows) >= min_pixels:
                boxes[obj.placed.index] = (int(cols.min()), int(rows.min()),
                                           int(cols.max() - cols.min() + 1),
                                           int(rows.max() - rows.min() + 1))
        return rgb, boxes

    def watch(self, width_px: int = 320, height_px: int = 240) -> NDArray[np.uint8]:
        """A picture of the robot from above and behind it, for the run's pictures only.

        Not a sensor: a camera behind the robot and to its left, 2.4 m up (above the
        walls), looks at the floor 0.35 m ahead of it, where the arm works.
        """
        x, y, yaw = self.robot_pose()
        c, s = math.cos(yaw), math.sin(yaw)
        eye = [x - 0.7 * c - 0.9 * s, y - 0.7 * s + 0.9 * c, 2.4]
        target = [x + 0.35 * c, y + 0.35 * s, 0.35]
        view = self._p.computeViewMatrix(eye, target, [0.0, 0.0, 1.0])
        proj = self._p.computeProjectionMatrixFOV(50.0, width_px / height_px, 0.1, 10.0)
        rgba = self._p.getCameraImage(width_px, height_px, view, proj,
                                      renderer=pybullet.ER_TINY_RENDERER,
                                      flags=pybullet.ER_NO_SEGMENTATION_MASK,
                                      **self.render_kwargs())[2]
        return np.ascontiguousarray(np.asarray(rgba, np.uint8).reshape(height_px, width_px,
                                                                       4)[..., :3])

    def render_kwargs(self) -> dict[str, Any]:
        """Lighting arguments for getCameraImage."""
        light = self.lighting
        return {
            "lightDirection": list(light.direction),
            "lightColor": list(light.colour),
            "lightAmbientCoeff": light.ambient,
            "lightDiffuseCoeff": light.diffuse,
            "lightSpecularCoeff": light.specular,
            "shadow": 1 if self.config.shadows else 0,
        }

    # ------------------------------------------------------------------ building

    def _jitter(self, rgb: tuple[float, float, float]) -> list[float]:
        if not self.scenario.randomise_lighting:
            return [*rgb, 1.0]
        scale = self._colour_rng.uniform(0.85, 1.15, size=3)
        return [*np.clip(np.asarray(rgb) * scale, 0, 1).tolist(), 1.0]

    def _static_box(self, box: Box2D, z0: float, z1: float, rgb: tuple[float, float, float],
                    collide: bool = True) -> int:
        (sx, sy), (cx, cy) = box.size, box.centre
        half = [sx / 2, sy / 2, (z1 - z0) / 2]
        col = self._p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half) if collide else -1
        vis = self._p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                        rgbaColor=self._jitter(rgb))
        return int(self._p.createMultiBody(0, col, vis, [cx, cy, (z0 + z1) / 2]))

    def _obstacle(self, spec: ObstacleSpec) -> int:
        """A box the map does not have, standing on the floor."""
        half = [v / 2 for v in spec.size_m]
        col = self._p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = self._p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                        rgbaColor=[*OBSTACLE_RGB, 1.0])
        quat = self._p.getQuaternionFromEuler((0.0, 0.0, math.radians(spec.yaw_deg)))
        return int(self._p.createMultiBody(0, col, vis, [spec.x_m, spec.y_m, half[2]], quat))

    def _floor(self, box: Box2D, rgb: tuple[float, float, float], tile_m: float = 1.0) -> int:
        """A floor slab: a box to stand on, drawn as a grid of upward quads.

        One-sided quads halve the fragments of a box; 1 m tiles keep each triangle's screen
        bounding box small where the floor passes under the camera (measured: 18.5 ms a
        frame against 20.0 ms with one quad per room).
        """
        (sx, sy), (cx, cy) = box.size, box.centre
        col = self._p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[sx / 2, sy / 2, 0.025],
                                           collisionFramePosition=[0, 0, -0.025])
        nx, ny = max(1, round(sx / tile_m)), max(1, round(sy / tile_m))
        xs, ys = np.linspace(-sx / 2, sx / 2, nx + 1), np.linspace(-sy / 2, sy / 2, ny + 1)
        vertices = [[float(x), float(y), 0.0] for y in ys for x in xs]
        indices: list[int] = []
        for j in range(ny):
            for i in range(nx):
                a = j * (nx + 1) + i
                indices += [a, a + 1, a + nx + 2, a, a + nx + 2, a + nx + 1]
        vis = self._p.createVisualShape(
            pybullet.GEOM_MESH, vertices=vertices, indices=indices,
            normals=[[0.0, 0.0, 1.0]] * len(vertices),
            uvs=[[(x + sx / 2) / sx, (y + sy / 2) / sy] for x, y, _ in vertices],
            rgbaColor=self._jitter(rgb),
        )
        return int(self._p.createMultiBody(0, col, vis, [cx, cy, 0.0]))

    def _build(self, cache_dir: Path | None) -> None:
        p = self._p
        p.resetSimulation()
        p.setGravity(0, 0, -9.81)
        p.setTimeStep(self.dt_s)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
        if self.config.gui:
            p.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        # TinyRenderer draws bodies in creation order and pays for every fragment, hidden or
        # not, but far less for one that fails the depth test: create what usually occludes
        # (small, near things) first and the large floor slabs last.
        self.objects = tuple(self._spawn_fruit(o, cache_dir) for o in self.scenario.placed)
        self.furniture_bodies = [
            self._static_box(part.footprint, part.z_min_m, part.z_max_m, part.rgb)
            for f in self.layout.furniture for part in f.parts
        ]
        self.obstacle_bodies = [self._obstacle(o) for o in self.scenario.obstacles]
        height = self.layout.wall_height_m
        # Interior walls before exterior ones: they stand in front of them more often.
        ext = self.layout.extent
        interior_first = sorted(
            self.layout.walls,
            key=lambda w: not ext.contains(w.footprint.centre[0], w.footprint.centre[1], 0.1),
        )
        self.wall_bodies = [self._static_box(w.footprint, 0.0, height, WALL_RGB)
                            for w in interior_first]
        # The rooms' floor slabs are the ground (a GEOM_PLANE would be drawn with pybullet's
        # checker texture and z-fight with them).
        self.floor_bodies = [self._floor(room.bounds, room.floor_rgb) for room in self.layout.rooms]
        self._solid = {*self.furniture_bodies, *self.obstacle_bodies, *self.wall_bodies}

    def _spawn_fruit(self, placed: PlacedObject, cache_dir: Path | None) -> WorldObject:
        p = self._p
        asset = fruit_asset(placed.kind, placed.variant, placed.instance_seed, cache_dir)
        mesh = str(asset.mesh_path)
        # Static bodies may use the exact triangle mesh, so the lidar sees the banana's curve.
        col = p.createCollisionShape(pybullet.GEOM_MESH, fileName=mesh,
                                     flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH)
        vis = p.createVisualShape(pybullet.GEOM_MESH, fileName=mesh)
        centre_z = placed.base_z_m + asset.half_extents_m[2]
        quat = p.getQuaternionFromEuler((0.0, 0.0, placed.yaw_rad))
        body = int(p.createMultiBody(0, col, vis, [placed.x_m, placed.y_m, centre_z], quat))
        texture = p.loadTexture(str(asset.texture_path))
        p.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1])
        return WorldObject(placed, asset, body, centre_z)

    def _spawn_robot(self, rng: np.random.Generator) -> PybulletRobot:
        x, y, yaw_deg = self.scenario.robot_start
        quat = self._p.getQuaternionFromEuler((0.0, 0.0, math.radians(yaw_deg)))
        body = int(self._p.loadURDF(str(robot_urdf_path()), [x, y, 0.0], quat))
        info = self._p.getDynamicsInfo(body, -1)
        self._base_inertial = (info[3], info[4])  # COM pose in base_link's frame
        robot = PybulletRobot(
            self._p, body, self.config.robot, rng, clock=lambda: self.time_s,
            render_kwargs=self.render_kwargs,
        )
        # Let the robot settle on its wheels before anything reads a sensor.
        for _ in range(self.config.physics_hz // 4):
            self._p.stepSimulation()
        robot.reset_odometry()
        return robot


def _box_distance_m(spec: ObstacleSpec, x_m: Any, y_m: Any) -> Any:
    """Distance from points (floats or arrays) to an obstacle's footprint (0 inside it)."""
    yaw = math.radians(spec.yaw_deg)
    dx, dy = x_m - spec.x_m, y_m - spec.y_m
    lx = np.abs(math.cos(yaw) * dx + math.sin(yaw) * dy) - spec.size_m[0] / 2
    ly = np.abs(-math.sin(yaw) * dx + math.cos(yaw) * dy) - spec.size_m[1] / 2
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
