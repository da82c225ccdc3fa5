"""MCAP logs of trials: every signal of the loop on its own channel, readable in Foxglove.

One file per trial. Messages are JSON (``message_encoding = "json"``) with a JSON Schema per
channel (``schema encoding = "jsonschema"``); log and publish times are the simulation time
in nanoseconds, so that a log replays on the trial's own clock. Channels:

=====================  ==============================================================
``/platform``          commanded roll, pitch and rates; the plant's platform body angles
``/joints/target``     the controller's 10 joint targets (rad)
``/joints/angle``      the plant's 10 joint angles (rad)
``/joints/velocity``   the plant's 10 joint rates (rad/s)
``/fsr/raw``           the 8 FSR forces of the plant (contact normal forces, N)
``/fsr/measured``      the 8 noisy FSR readings of the sensors and the load per foot (N)
``/cop``               CoP true (plant), raw (from the noisy readings), filtered (Kalman),
                       desired, and the three errors to the desired CoP (m)
``/state``             the state S = [X_CoP, Y_CoP, q_Ap, q̇_Ap, q_Ar, q̇_Ar], raw and filtered
``/controller/action`` the action [Δq_Ap, Δq_Ar] reported by the controller (rad)
``/reward``            the paper's reward of the step and whether the CoP is in the stable region
``/flags``             fallen, fall cause, CoP valid
=====================  ==============================================================

The trial's summary row is stored as the metadata record ``trial``. There is no filtered FSR
signal: the sensors filter the state S, not the forces, so FSRs come as the plant's forces and
the readings with noise.

A time series with the poses of :mod:`harness.logs.poses` (a trial run as
:class:`~harness.logs.poses.PoseTrial`) also gets the 3-D channels of :mod:`harness.logs.scene`
(``/tf``, ``/scene/robot``, ``/scene/markers``) in Foxglove's protobuf schemas, which the
Foxglove 3-D panel draws.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.logs.poses import FRAMES, has_poses, pose_columns
from harness.robot.nao import FSRS, JOINTS
from harness.trials.reward import in_stable_region, rewards
from harness.trials.trial import FALL_CAUSES

# topic -> [(field, column of the trial's time series, JSON type, unit)]
Field = tuple[str, str, str, str]


def _channels() -> dict[str, list[Field]]:
    ch: dict[str, list[Field]] = {
        "/platform": [
            ("roll_rad", "platform_roll_rad", "number", "rad"),
            ("pitch_rad", "platform_pitch_rad", "number", "rad"),
            ("roll_rate_rad_s", "platform_roll_rate_rad_s", "number", "rad/s"),
            ("pitch_rate_rad_s", "platform_pitch_rate_rad_s", "number", "rad/s"),
            ("body_roll_rad", "plant_platform_body_roll_rad", "number", "rad"),
            ("body_pitch_rad", "plant_platform_body_pitch_rad", "number", "rad"),
        ],
        "/joints/target": [(j, f"controller_target_{j}_rad", "number", "rad") for j in JOINTS],
        "/joints/angle": [(j, f"plant_q_{j}_rad", "number", "rad") for j in JOINTS],
        "/joints/velocity": [(j, f"plant_qd_{j}_rad_s", "number", "rad/s") for j in JOINTS],
        "/fsr/raw": [(f, f"plant_fsr_{f}_N", "number", "N") for f in FSRS],
        "/fsr/measured": [(f, f"sensors_fsr_{f}_meas_N", "number", "N") for f in FSRS]
        + [
            ("load_left", "sensors_load_left_N", "number", "N"),
            ("load_right", "sensors_load_right_N", "number", "N"),
        ],
        "/cop": [
            ("true_x_m", "plant_cop_x_m", "number", "m"),
            ("true_y_m", "plant_cop_y_m", "number", "m"),
            ("raw_x_m", "sensors_cop_x_raw_m", "number", "m"),
            ("raw_y_m", "sensors_cop_y_raw_m", "number", "m"),
            ("filtered_x_m", "sensors_cop_x_m", "number", "m"),
            ("filtered_y_m", "sensors_cop_y_m", "number", "m"),
            ("desired_x_m", "cop_x_desired_m", "number", "m"),
            ("desired_y_m", "cop_y_desired_m", "number", "m"),
            ("err_true_m", "cop_err_true_m", "number", "m"),
            ("err_raw_m", "cop_err_raw_m", "number", "m"),
            ("err_filtered_m", "cop_err_filtered_m", "number", "m"),
        ],
        "/state": [
            (f"{name}{suffix}", f"sensors_{name}{raw}_{unit_col}", "number", unit)
            for suffix, raw in (("", ""), ("_raw", "_raw"))
            for name, unit_col, unit in (
                ("cop_x", "m", "m"),
                ("cop_y", "m", "m"),
                ("q_ap", "rad", "rad"),
                ("qd_ap", "rad_s", "rad/s"),
                ("q_ar", "rad", "rad"),
                ("qd_ar", "rad_s", "rad/s"),
            )
        ],
        "/controller/action": [
            ("pitch_rad", "controller_action_pitch_rad", "number", "rad"),
            ("roll_rad", "controller_action_roll_rad", "number", "rad"),
        ],
        "/reward": [
            ("reward", "reward", "number", ""),
            ("in_stable_region", "in_stable_region", "boolean", ""),
        ],
        "/flags": [
            ("fallen", "plant_fallen", "boolean", ""),
            ("fall_cause", "plant_fall_cause", "integer", ""),
            ("fall_cause_text", "fall_cause_text", "string", ""),
            ("cop_valid", "sensors_cop_valid", "boolean", ""),
        ],
    }
    return ch


CHANNELS: dict[str, list[Field]] = _channels()


def reward(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The paper's reward per step (:mod:`harness.trials.reward`), and whether the CoP is in the
    stable region; S is the filtered state the controller sees."""
    dx = frame["sensors_cop_x_m"].to_numpy(float) - frame["cop_x_desired_m"].to_numpy(float)
    dy = frame["sensors_cop_y_m"].to_numpy(float) - frame["cop_y_desired_m"].to_numpy(float)
    r = rewards(
        dx,
        dy,
        frame["sensors_qd_ap_rad_s"].to_numpy(float),
        frame["sensors_qd_ar_rad_s"].to_numpy(float),
        frame["plant_fallen"].to_numpy(bool),
    )
    return r, in_stable_region(dx, dy)


def _schema(topic: str, fields: Sequence[Field]) -> bytes:
    props: dict[str, Any] = {}
    for name, _column, kind, unit in fields:
        # NaN is not JSON: a value that is not a number (a CoP with both feet unloaded) is null.
        spec: dict[str, Any] = {"type": [kind, "null"] if kind == "number" else kind}
        if unit:
            spec["description"] = f"unit: {unit}"
        props[name] = spec
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": topic.strip("/").replace("/", "."),
        "type": "object",
        "properties": props,
        "required": [f[0] for f in fields],
        "additionalProperties": False,
    }
    return json.dumps(schema, sort_keys=True).encode()


def _column_values(frame: pd.DataFrame, column: str, kind: str) -> list[Any]:
    values = frame[column].to_numpy()
    if kind == "number":
        return [float(v) if math.isfinite(v) else None for v in values.astype(float)]
    if kind == "boolean":
        return [bool(v) for v in values]
    if kind == "integer":
        return [int(v) for v in values]
    return [str(v) for v in values]


def _with_derived(frame: pd.DataFrame) -> pd.DataFrame:
    out = frame.copy()
    r, inside = reward(frame)
    out["reward"] = r
    out["in_stable_region"] = inside
    out["fall_cause_text"] = [FALL_CAUSES.get(int(c), str(c)) for c in frame["plant_fall_cause"]]
    return out


def write_trial_mcap(
    stream: io.IOBase | Any, frame: pd.DataFrame, summary: Mapping[str, Any], trial_id: str
) -> None:
    """Write the trial's time series as MCAP to a binary stream."""
    from mcap.writer import Writer

    data = _with_derived(frame)
    times = [round(float(t) * 1e9) for t in data["time_s"]]
    writer = Writer(stream)
    writer.start(profile="", library="nao-balance-harness")
    scene = _SceneChannels(writer, data) if has_poses(data) else None
    columns: dict[str, list[tuple[str, list[Any]]]] = {}
    channel_ids: dict[str, int] = {}
    for topic, fields in CHANNELS.items():
        schema_id = writer.register_schema(
            name=topic.strip("/").replace("/", "."),
            encoding="jsonschema",
            data=_schema(topic, fields),
        )
        channel_ids[topic] = writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schema_id
        )
        columns[topic] = [(name, _column_values(data, col, kind)) for name, col, kind, _ in fields]
    # Time-major order: a reader streaming the file sees every channel advance together.
    for i, t_ns in enumerate(times):
        if scene is not None:
            scene.add(i, t_ns)
        for topic, cols in columns.items():
            msg = {name: values[i] for name, values in cols}
            writer.add_message(
                channel_id=channel_ids[topic],
                log_time=t_ns,
                publish_time=t_ns,
                sequence=i,
                data=json.dumps(msg, separators=(",", ":")).encode(),
            )
    meta = {key: str(value) for key, value in summary.items()}
    meta["trial_id"] = trial_id
    writer.add_metadata("trial", meta)
    writer.finish()


class _SceneChannels:
    """The protobuf channels of :mod:`harness.logs.scene`, written step by step."""

    def __init__(self, writer: Any, data: pd.DataFrame) -> None:
        from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
        from mcap_protobuf.schema import register_schema

        from harness.logs import scene

        self.writer = writer
        self.scene = scene
        # The schema record is the FileDescriptorSet of the published message: what
        # Foxglove (and any protobuf reader) decodes the messages with.
        tf_schema = register_schema(writer, FrameTransforms)
        scene_schema = register_schema(writer, SceneUpdate)
        self.channels = {
            topic: writer.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=schema_id
            )
            for topic, schema_id in (
                (scene.TF_TOPIC, tf_schema),
                (scene.ROBOT_TOPIC, scene_schema),
                (scene.MARKERS_TOPIC, scene_schema),
            )
        }
        self.poses = np.stack(
            [data[pose_columns(f)].to_numpy(float) for f in FRAMES], axis=1
        )  # (steps, frames, 7)
        self.fsr = data[[f"plant_fsr_{f}_N" for f in FSRS]].to_numpy(float)
        self.cops = {
            label: data[list(columns)].to_numpy(float)
            for label, columns in (
                ("true", ("plant_cop_x_m", "plant_cop_y_m")),
                ("filtered", ("sensors_cop_x_m", "sensors_cop_y_m")),
                ("desired", ("cop_x_desired_m", "cop_y_desired_m")),
            )
        }

    def _put(self, topic: str, message: Any, i: int, t_ns: int) -> None:
        self.writer.add_message(
            channel_id=self.channels[topic],
            log_time=t_ns,
            publish_time=t_ns,
            sequence=i,
            data=message.SerializeToString(),
        )

    def add(self, i: int, t_ns: int) -> None:
        scene = self.scene
        # Transforms first: a reader that meets the scene sees its frames already placed.
        self._put(scene.TF_TOPIC, scene.frame_transforms(t_ns, self.poses[i]), i, t_ns)
        if i == 0:
            self._put(scene.ROBOT_TOPIC, scene.robot_scene(t_ns), i, t_ns)
        cops = {label: (float(v[i, 0]), float(v[i, 1])) for label, v in self.cops.items()}
        self._put(scene.MARKERS_TOPIC, scene.markers_scene(t_ns, self.fsr[i], cops), i, t_ns)


def trial_mcap_bytes(frame: pd.DataFrame, summary: Mapping[str, Any], trial_id: str) -> bytes:
    """The MCAP log of a trial as bytes (built in the worker, written by the sweep)."""
    buffer = io.BytesIO()
    write_trial_mcap(buffer, frame, summary, trial_id)
    return buffer.getvalue()


def read_channels(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """Every message of the JSON channels of an MCAP trial log by topic: (log time ns,
    decoded JSON). The protobuf channels of :mod:`harness.logs.scene` are left out. A file that
    is not a whole MCAP log is a :class:`~harness.common.errors.HarnessError` of one line."""
    from mcap.reader import make_reader

    from harness.logs.mcap_files import reading_mcap

    path = Path(path)
    out: dict[str, list[tuple[int, dict]]] = {}
    with reading_mcap(path), open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding != "json":
                continue
            out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out
