"""``harness replay``: the 3-D replay of a trial log as a GIF (or MP4), without Foxglove.

Everything drawn comes from the log itself: the shapes of ``/scene/robot``, placed by the
transforms of ``/tf``, and the FSR points and CoPs of ``/scene/markers``, all decoded with
the schemas stored in the file (as Foxglove decodes them). Frames are drawn with
matplotlib's Agg canvas (no GUI backend); a GIF is written with Pillow, which matplotlib
already depends on, and an MP4 through an ``ffmpeg`` on the PATH.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.common.errors import HarnessError, ParameterError
from harness.logs.poses import WORLD_FRAME, quaternion_matrix
from harness.logs.scene import MARKERS_TOPIC, ROBOT_TOPIC, TF_TOPIC

SUFFIXES = (".gif", ".mp4")
# The view: world frame, the robot standing at the origin, about 0.4 m tall.
LIMITS_M = ((-0.18, 0.18), (-0.18, 0.18), (-0.06, 0.56))


@dataclass
class Shape:
    """A drawn primitive in its frame: a box (size = edges) or a sphere (size = diameter)."""

    kind: str  # "cube" | "sphere"
    centre: np.ndarray
    size: np.ndarray
    colour: tuple[float, float, float, float]
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))  # in its frame


@dataclass
class Log:
    """What the replay needs from a trial log."""

    times_ns: np.ndarray  # (steps,)
    poses: dict[str, np.ndarray]  # frame -> (steps, 7): x, y, z, qw, qx, qy, qz
    shapes: dict[str, list[Shape]]  # frame -> shapes, from /scene/robot
    markers: list[Any] = field(default_factory=list)  # decoded /scene/markers per step
    title: str = ""


def check_out(out: Path) -> None:
    if out.suffix.lower() not in SUFFIXES:
        raise ParameterError("{out} {path!r} must end in .gif or .mp4", "out", path=str(out))
    if out.is_dir():
        raise ParameterError("{out} {path!r} is a folder", "out", path=str(out))


def read_log(path: Path) -> Log:
    """Read the 3-D channels of a trial log; a user error if it is not one."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from harness.logs.mcap_files import reading_mcap

    times: list[int] = []
    poses: dict[str, list[list[float]]] = {}
    shapes: dict[str, list[Shape]] = {}
    markers: list[Any] = []
    title = ""
    with reading_mcap(path), open(path, "rb") as f:
        # CRCs checked: a damaged chunk is refused rather than drawn
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        topics = [TF_TOPIC, ROBOT_TOPIC, MARKERS_TOPIC]
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            if channel.topic == TF_TOPIC:
                times.append(message.log_time)
                for tf in decoded.transforms:
                    if tf.parent_frame_id != WORLD_FRAME:
                        continue
                    tr, q = tf.translation, tf.rotation
                    poses.setdefault(tf.child_frame_id, []).append(
                        [tr.x, tr.y, tr.z, q.w, q.x, q.y, q.z]
                    )
            elif channel.topic == ROBOT_TOPIC and not shapes:
                shapes = _shapes(decoded)
            elif channel.topic == MARKERS_TOPIC:
                markers.append(decoded)
        for record in reader.iter_metadata():
            if record.name == "trial":
                title = _title(record.metadata)
    if not times or not shapes:
        raise HarnessError(
            f"{str(path)!r} has no {TF_TOPIC} transforms or no {ROBOT_TOPIC} scene "
            "(write it with harness evaluate --log or a sweep's --log-trials)"
        )
    frames = {name: np.asarray(rows, dtype=float) for name, rows in poses.items()}
    if any(len(rows) != len(times) for rows in frames.values()):
        raise HarnessError(f"{str(path)!r}: a frame is missing from some {TF_TOPIC} messages")
    missing = sorted(set(shapes) - set(frames))
    if missing:
        raise HarnessError(f"{str(path)!r}: no transform of frame {missing[0]!r}")
    if len(markers) != len(times):
        markers = []
    return Log(np.asarray(times), frames, shapes, markers, title)


def _title(meta: dict[str, str]) -> str:
    head = f"{meta.get('controller', '')}  {meta.get('scenario', '')}".strip()
    if meta.get("success") == "False" and meta.get("fall_time_s", "nan") != "nan":
        head += f"\nfell at {float(meta['fall_time_s']):.2f} s ({meta.get('fall_cause', '')})"
    return head


def _rgba(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _shapes(update: Any) -> dict[str, list[Shape]]:
    out: dict[str, list[Shape]] = {}
    for entity in update.entities:
        items = out.setdefault(entity.frame_id, [])
        for kind, primitives in (("cube", entity.cubes), ("sphere", entity.spheres)):
            for prim in primitives:
                o = prim.pose.orientation
                # an unset orientation reads (0, 0, 0, 0): the identity
                q = np.array([o.w, o.x, o.y, o.z]) if (o.w, o.x, o.y, o.z) != (0, 0, 0, 0) else None
                R = quaternion_matrix(q / np.linalg.norm(q)) if q is not None else np.eye(3)
                items.append(
                    Shape(kind, _vec(prim.pose.position), _vec(prim.size), _rgba(prim.color), R)
                )
    return out


# ---- geometry of the drawn faces ----------------------------------------------------------------
_CUBE = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_CUBE_FACES = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]


def _sphere_faces(n_lat: int = 6, n_lon: int = 10) -> list[np.ndarray]:
    """Quadrilaterals of a unit-diameter UV sphere (few faces: a picture, not a mesh)."""
    lat = np.linspace(-math.pi / 2, math.pi / 2, n_lat + 1)
    lon = np.linspace(0.0, 2 * math.pi, n_lon + 1)
    faces = []
    for i in range(n_lat):
        for j in range(n_lon):
            quad = []
            for a, b in ((i, j), (i, j + 1), (i + 1, j + 1), (i + 1, j)):
                quad.append(
                    0.5
                    * np.array(
                        [
                            math.cos(lat[a]) * math.cos(lon[b]),
                            math.cos(lat[a]) * math.sin(lon[b]),
                            math.sin(lat[a]),
                        ]
                    )
                )
            faces.append(np.array(quad))
    return faces


_SPHERE = _sphere_faces()


def _local_faces(shape: Shape) -> list[np.ndarray]:
    R = shape.rotation
    if shape.kind == "cube":
        corners = shape.centre + (_CUBE * shape.size) @ R.T
        return [corners[list(face)] for face in _CUBE_FACES]
    return [shape.centre + (quad * shape.size) @ R.T for quad in _SPHERE]


def _to_world(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ quaternion_matrix(pose[3:]).T + pose[:3]


def _marker_points(update: Any, pose_of) -> tuple[np.ndarray, list, np.ndarray, list]:
    """World positions, colours and sizes of the marker dots; world polylines (closed)."""
    points, colours, sizes, loops = [], [], [], []
    for entity in update.entities:
        pose = pose_of(entity.frame_id)
        if pose is None:
            continue
        for ball in entity.spheres:
            points.append(_to_world(pose, _vec(ball.pose.position)[None, :])[0])
            colours.append(_rgba(ball.color))
            sizes.append(ball.size.x)
        for line in entity.lines:
            pts = np.array([[p.x, p.y, p.z] for p in line.points]) + _vec(line.pose.position)
            world = _to_world(pose, pts)
            loops.append((np.vstack([world, world[:1]]), _rgba(line.color)))
    return np.array(points).reshape(-1, 3), colours, np.array(sizes), loops


# ---- drawing ------------------------------------------------------------------------------------
def frame_indices(times_ns: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """The logged step shown in each animation frame: one frame every speed/fps seconds of
    trial time, the last step included."""
    t = (times_ns - times_ns[0]) / 1e9
    wanted = np.arange(0.0, t[-1] + 1e-9, speed / fps)
    index = np.searchsorted(t, wanted - 1e-9)
    index = np.clip(index, 0, len(t) - 1)
    if index[-1] != len(t) - 1:
        index = np.append(index, len(t) - 1)
    return index


class Renderer:
    """Draws one step of a log into an RGB image (one figure, reused for every frame)."""

    def __init__(self, log: Log, size_px: int = 400, dpi: int = 100) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the projection)
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        self.log = log
        inch = size_px / dpi
        self.fig = Figure(figsize=(inch, inch), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.0, 0.0, 1.0, 0.9), projection="3d")
        # Draw in the order given (platform, robot, markers) rather than by mean depth: the
        # camera looks from above, so the markers on the platform and soles stay visible.
        ax.computed_zorder = False
        ax.set_xlim(*LIMITS_M[0])
        ax.set_ylim(*LIMITS_M[1])
        ax.set_zlim(*LIMITS_M[2])
        ax.set_box_aspect([hi - lo for lo, hi in LIMITS_M], zoom=1.15)
        ax.view_init(elev=14, azim=-60)
        ax.set_axis_off()
        self.ax = ax
        # Every face of one frame's shapes, in that frame's coordinates.
        self.faces: list[tuple[str, np.ndarray]] = []
        colours = []
        self.platform_faces: list[tuple[str, np.ndarray]] = []
        platform_colours = []
        for frame, shapes in log.shapes.items():
            for shape in shapes:
                for face in _local_faces(shape):
                    if frame == "platform":
                        self.platform_faces.append((frame, face))
                        platform_colours.append(shape.colour)
                    else:
                        self.faces.append((frame, face))
                        colours.append(shape.colour)
        self.platform = Poly3DCollection(
            [f for _, f in self.platform_faces], facecolors=platform_colours, edgecolors="0.5",
            linewidths=0.3, zorder=1,
        )  # fmt: skip
        self.robot = Poly3DCollection(
            [f for _, f in self.faces], facecolors=colours, edgecolors="0.15", linewidths=0.3,
            zorder=2,
        )  # fmt: skip
        ax.add_collection3d(self.platform)
        ax.add_collection3d(self.robot)
        self.dots = ax.scatter([], [], [], s=[], depthshade=False, zorder=4)
        self.loops: list[Any] = []
        self.fig.text(0.5, 0.985, log.title, fontsize=7, va="top", ha="center")
        self.text = self.fig.text(0.02, 0.93, "", fontsize=8, va="top", family="monospace")

    def _pose(self, frame: str, i: int) -> np.ndarray | None:
        poses = self.log.poses.get(frame)
        return None if poses is None else poses[i]

    def draw(self, i: int) -> np.ndarray:
        """The RGB image (h, w, 3) of step ``i``."""
        log = self.log
        self.platform.set_verts(
            [_to_world(log.poses[fr][i], face) for fr, face in self.platform_faces]
        )
        self.robot.set_verts([_to_world(log.poses[fr][i], face) for fr, face in self.faces])
        for line in self.loops:
            line.remove()
        self.loops = []
        if log.markers:
            points, colours, sizes, loops = _marker_points(
                log.markers[i], lambda frame: self._pose(frame, i)
            )
            self.dots._offsets3d = (points[:, 0], points[:, 1], points[:, 2])
            self.dots.set_facecolors(colours)
            self.dots.set_edgecolors(colours)
            # marker area in points²: a 16 mm dot about 7 points across at this view
            self.dots.set_sizes((sizes * 450.0) ** 2)
            for pts, colour in loops:
                (line,) = self.ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=colour, lw=1.2,
                                       zorder=3)  # fmt: skip
                self.loops.append(line)
        platform = log.poses.get("platform")
        t = (log.times_ns[i] - log.times_ns[0]) / 1e9
        label = f"t = {t:5.2f} s"
        if platform is not None:
            R = quaternion_matrix(platform[i, 3:])
            # R = Rx(roll)·Ry(pitch) (the plant's composition): pitch from R[0, 2]
            pitch = math.degrees(math.asin(max(-1.0, min(1.0, R[0, 2]))))
            roll = math.degrees(math.atan2(-R[1, 2], R[2, 2]))
            # + 0.0: no "-0.0" for a level platform
            label += f"\nroll {round(roll, 1) + 0.0:6.1f}°  pitch {round(pitch, 1) + 0.0:6.1f}°"
        self.text.set_text(label)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()


def _write_atomic(out: Path, write) -> Path:
    """Write through a temporary file in the target folder, renamed into place."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=out.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def _save_gif(frames: list[np.ndarray], fps: float, path: Path) -> None:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    # One adaptive palette from the first frame for all: no flicker, smaller file.
    palette = images[0].quantize(colors=32, method=Image.Quantize.MEDIANCUT)
    quantized = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    buffer = io.BytesIO()
    quantized[0].save(
        buffer, format="GIF", save_all=True, append_images=quantized[1:],
        duration=round(1000.0 / fps), loop=0, optimize=True,
    )  # fmt: skip
    path.write_bytes(buffer.getvalue())


def _save_mp4(renderer: Renderer, indices: np.ndarray, fps: float, path: Path) -> None:
    from matplotlib.animation import FFMpegWriter

    writer = FFMpegWriter(fps=fps)
    with writer.saving(renderer.fig, str(path), dpi=renderer.fig.dpi):
        for i in indices:
            renderer.draw(int(i))
            writer.grab_frame()


def render(
    log_path: Path, out: Path, fps: float = 10.0, speed: float = 1.0, size_px: int = 400
) -> tuple[Path, int]:
    """Render a trial log to ``out`` (.gif or .mp4); returns the path and the frame count."""
    check_out(out)
    for name, value in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(
                "{" + name + "} = {value!r} must be a positive number", name, value=value
            )
    if not 100 <= size_px <= 2000:
        raise ParameterError(
            "{size_px} = {value!r} must be within 100 and 2000 pixels", "size_px", value=size_px
        )
    mp4 = out.suffix.lower() == ".mp4"
    if mp4:
        from matplotlib.animation import FFMpegWriter

        if not FFMpegWriter.isAvailable():
            raise ParameterError("{out} .mp4 needs ffmpeg on the PATH; write a .gif instead", "out")
    log = read_log(log_path)
    indices = frame_indices(log.times_ns, fps, speed)
    renderer = Renderer(log, size_px=size_px)
    if mp4:
        _write_atomic(out, lambda tmp: _save_mp4(renderer, indices, fps, tmp))
    else:
        frames = [renderer.draw(int(i)) for i in indices]
        _write_atomic(out, lambda tmp: _save_gif(frames, fps, tmp))
    return out, len(indices)
