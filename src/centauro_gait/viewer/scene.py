"""The MeshCat scene of a walk: CENTAURO's meshes and the plan's markers, animated.

Drawn (MeshCat paths under ``/meshcat``):

- ``centauro/visuals/*``: the robot's 45 visual meshes (Pinocchio's ``MeshcatVisualizer``),
  placed at each frame's configuration;
- ``walk/com``, ``walk/zmp``: spheres at the CoM (black) and the planned ZMP (purple), moving;
  ``walk/com_path``, ``walk/zmp_path``: their whole paths as lines;
- ``walk/footholds/<leg>``: a disc at every foothold, in the leg's colour of the plots
  (FL blue, FR orange, RR green, RL red);
- ``walk/support/<i>``: the support polygon of each run of knots with the same stance feet,
  outlined in the colour of the swinging leg (grey with four feet down), visible only while
  it holds.

The time of the animation is the run's time minus that of the first frame (s).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from ..exceptions import CentauroGaitError
from .animation import ViewData

#: Leg colours (report order FL, FR, RR, RL), matplotlib's tab:blue/orange/green/red.
LEG_COLORS = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728)
COM_COLOR, ZMP_COLOR, STANCE4_COLOR = 0x111111, 0x9467BD, 0x777777
#: Marker sizes (m): CoM and ZMP sphere radii, foothold disc radius and thickness.
COM_RADIUS, ZMP_RADIUS, FOOTHOLD_RADIUS, FOOTHOLD_THICKNESS = 0.035, 0.025, 0.04, 0.004
#: Height of the ground markers above z = 0 (m), so that they are not hidden by the grid.
GROUND_Z = 0.003
ROBOT_NODE = "centauro"


def import_meshcat() -> tuple[Any, Any, Any]:
    """(meshcat, meshcat.geometry, meshcat.animation); a clear error without the extra."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError:
        raise CentauroGaitError(
            "the viewer needs meshcat: pip install 'centauro-gait[viewer]'"
        ) from None
    return meshcat, meshcat.geometry, meshcat.animation


class RecordingWindow:
    """A MeshCat window that keeps the lowered commands instead of sending them to a server.

    ``meshcat.Visualizer(window=RecordingWindow())`` draws without starting the zmq server;
    :mod:`centauro_gait.viewer.export` turns :attr:`commands` into a self-contained HTML.
    """

    def __init__(self) -> None:
        self.commands: list[dict] = []

    def send(self, command) -> None:
        self.commands.append(command.lower())


def robot_visualizer(vis) -> Any:
    """Pinocchio's ``MeshcatVisualizer`` of CENTAURO (visual meshes only) drawing into ``vis``."""
    try:
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError:
        raise CentauroGaitError(
            "the viewer needs Pinocchio: pip install 'centauro-gait[viewer]'"
        ) from None
    model, visual = robot_models()
    viz = MeshcatVisualizer(model, None, visual)
    viz.initViewer(viewer=vis, open=False)
    viz.loadViewerModel(rootNodeName=ROBOT_NODE)
    return viz


@lru_cache(maxsize=1)
def robot_models() -> tuple[Any, Any]:
    """(model, visual geometry model) of CENTAURO, built once per process (reading the 45
    visual meshes takes ~4 s); read-only for their users."""
    import pinocchio as pin

    from ..wholebody.robot import find_centauro_description, load_robot

    base = find_centauro_description()
    urdf = str(base / "urdf" / "centauro.urdf")
    model = load_robot().model
    visual = pin.buildGeomFromUrdf(
        model, urdf, pin.GeometryType.VISUAL, package_dirs=[str(base.parents[2])]
    )
    return model, visual


def _disc(g, radius: float, thickness: float):
    """A flat cylinder lying on the ground (MeshCat cylinders stand along y)."""
    return g.Cylinder(thickness, radius)


def _ground_pose(x: float, y: float, z: float, upright_cylinder: bool = False) -> np.ndarray:
    T = np.eye(4)
    if upright_cylinder:  # cylinder axis y → z
        T[:3, :3] = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    T[:3, 3] = (x, y, z)
    return T


def _line(g, points: np.ndarray, color: int, loop: bool = False):
    pts = np.asarray(points, dtype=np.float32).T  # (3, P)
    mat = g.LineBasicMaterial(color=color, linewidth=2)
    cls = g.LineLoop if loop else g.Line
    return cls(g.PointsGeometry(pts), mat)


def _with_z(xy: np.ndarray, z: float) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z)])


def draw_markers(vis, data: ViewData) -> None:
    """The static markers: CoM and ZMP paths, footholds, support polygons (hidden)."""
    _, g, _ = import_meshcat()
    walk = vis["walk"]
    walk["com_path"].set_object(_line(g, data.com_path, COM_COLOR))
    walk["zmp_path"].set_object(_line(g, _with_z(data.zmp_path, GROUND_Z), ZMP_COLOR))
    walk["com"].set_object(g.Sphere(COM_RADIUS), g.MeshLambertMaterial(color=COM_COLOR))
    walk["zmp"].set_object(g.Sphere(ZMP_RADIUS), g.MeshLambertMaterial(color=ZMP_COLOR))
    for leg, pts in enumerate(data.footholds):
        mat = g.MeshLambertMaterial(color=LEG_COLORS[leg], opacity=0.8)
        node = walk["footholds"][str(leg + 1)]
        for i, (x, y) in enumerate(pts):
            disc = node[str(i)]
            disc.set_object(_disc(g, FOOTHOLD_RADIUS, FOOTHOLD_THICKNESS), mat)
            disc.set_transform(_ground_pose(x, y, GROUND_Z, upright_cylinder=True))
    for i, poly in enumerate(data.polygons):
        color = STANCE4_COLOR if poly.swing < 0 else LEG_COLORS[poly.swing]
        node = walk["support"][str(i)]
        node.set_object(_line(g, _with_z(poly.vertices, 2 * GROUND_Z), color, loop=True))
        node.set_property("visible", False)


def build_animation(vis, viz, data: ViewData):
    """The ``meshcat.animation.Animation`` of the walk: robot, CoM, ZMP and the visibility of
    each support polygon, one key per frame at ``data.fps``."""
    _, _, manim = import_meshcat()
    anim = manim.Animation(default_framerate=data.fps)
    root = viz.viewer
    try:
        for i in range(data.n_frames):
            with anim.at_frame(vis, i) as frame:
                viz.viewer = frame
                viz.display(data.q[i])
                frame["walk"]["com"].set_transform(_ground_pose(*data.com[i]))
                frame["walk"]["zmp"].set_transform(_ground_pose(*data.zmp[i], GROUND_Z))
    finally:
        viz.viewer = root
    t0 = float(data.times[0])
    for i, poly in enumerate(data.polygons):
        on = (poly.t_start - t0) * data.fps
        off = (poly.t_end - t0) * data.fps
        node = anim.at_frame(vis, 0)["walk"]["support"][str(i)]
        clip = node.get_clip()
        keys = ([(0.0, False)] if on > 0 else []) + [(max(on, 0.0), True), (off, False)]
        for frame_no, visible in keys:
            clip.set_property(frame_no, "visible", "boolean", visible)
    return anim


#: Direction of the camera from the centre of the walk (world: front left, above) and its
#: distance: :data:`CAMERA_MIN_DISTANCE` or :data:`CAMERA_SPAN_FACTOR` times the walk's extent
#: (the diagonal of the CoM path's box plus :data:`ROBOT_SIZE`), whichever is larger (m).
CAMERA_DIRECTION = (0.62, 0.55, 0.45)
CAMERA_MIN_DISTANCE, CAMERA_SPAN_FACTOR, ROBOT_SIZE = 3.0, 1.15, 1.0


def walk_centre(data: ViewData) -> np.ndarray:
    """Centre of the box of the CoM path in the plane (m)."""
    xy = data.com_path[:, :2]
    return 0.5 * (xy.min(axis=0) + xy.max(axis=0))


def set_camera(vis, data: ViewData) -> None:
    """Centre the walk on MeshCat's orbit target (the world origin: the scene ``/meshcat`` is
    shifted by minus :func:`walk_centre`, the axes hidden) and place the camera along
    :data:`CAMERA_DIRECTION` far enough to see all of it."""
    cx, cy = walk_centre(data)
    vis.set_transform(_ground_pose(-cx, -cy, 0.0))
    vis["/Axes"].set_property("visible", False)
    xy = data.com_path[:, :2]
    span = float(np.hypot(*(xy.max(axis=0) - xy.min(axis=0)))) + ROBOT_SIZE
    d = max(CAMERA_MIN_DISTANCE, CAMERA_SPAN_FACTOR * span)
    x, y, z = (d * np.asarray(CAMERA_DIRECTION) / np.linalg.norm(CAMERA_DIRECTION)).tolist()
    # MeshCat's camera lives in a y-up frame: (x, y, z)_world -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def draw_walk(vis, data: ViewData, play: bool = True) -> Any:
    """Draw the walk of ``data`` into the MeshCat visualizer ``vis`` and start its animation;
    return Pinocchio's visualizer (its ``viewer`` is ``vis``)."""
    viz = robot_visualizer(vis)
    viz.display(data.q[0])
    draw_markers(vis, data)
    vis["walk"]["com"].set_transform(_ground_pose(*data.com[0]))
    vis["walk"]["zmp"].set_transform(_ground_pose(*data.zmp[0], GROUND_Z))
    set_camera(vis, data)
    vis.set_animation(build_animation(vis, viz, data), play=play, repetitions=1)
    return viz
