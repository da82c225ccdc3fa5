"""The 3-D channels of a trial log, read back with the mcap reader and the published Foxglove
schemas: transforms equal to the plant's body poses, a scene naming every body once."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from cli_helpers import run_harness
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from harness.logs.mcap_log import CHANNELS, trial_mcap_bytes
from harness.logs.poses import FRAMES, PoseTrial, pose_columns, quaternion_matrix
from harness.logs.scene import MARKERS_TOPIC, ROBOT_TOPIC, TF_TOPIC
from harness.robot.exudyn_loader import exu
from harness.robot.geometry import standing_geometry
from harness.robot.nao import FSRS
from harness.trials.scenario import Scenario

SCENE_TOPICS = [TF_TOPIC, ROBOT_TOPIC, MARKERS_TOPIC]
EVALUATE = ["evaluate", "--controller", "ankle-pd", "--fx", "0.0333", "--fy", "0.0333",
            "--mx", "20", "--my", "20", "--duration", "2", "--no-plot"]  # fmt: skip


def decoded(path_or_file, topics=SCENE_TOPICS) -> dict[str, list[tuple[int, object]]]:
    """Messages by topic, decoded with the schema records stored in the file."""
    out: dict[str, list[tuple[int, object]]] = {}
    reader = make_reader(path_or_file, decoder_factories=[DecoderFactory()])
    for _, channel, message, value in reader.iter_decoded_messages(topics=topics):
        out.setdefault(channel.topic, []).append((message.log_time, value))
    return out


def transform_table(message) -> dict[str, np.ndarray]:
    """child frame -> (x, y, z, qw, qx, qy, qz) of a decoded FrameTransforms."""
    table = {}
    for tf in message.transforms:
        assert tf.parent_frame_id == "world"
        assert tf.child_frame_id not in table
        t, q = tf.translation, tf.rotation
        table[tf.child_frame_id] = np.array([t.x, t.y, t.z, q.w, q.x, q.y, q.z])
    return table


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp("scene")
    log = out / "trial.mcap"
    result = run_harness(*EVALUATE, "--out", str(out / "run"), "--log", str(log))
    assert result.returncode == 0, result.stderr
    series = pd.read_csv(out / "run" / "timeseries.csv")
    with open(log, "rb") as f:
        messages = decoded(f)
    return log, series, messages


def test_every_transform_equals_the_pose_in_timeseries_at_10_steps(evaluated):
    _, series, messages = evaluated
    tf = messages[TF_TOPIC]
    assert len(tf) == len(series) == 201
    for i in np.linspace(0, len(series) - 1, 10).round().astype(int):
        t_ns, message = tf[i]
        row = series.iloc[i]
        assert t_ns == round(row["time_s"] * 1e9)
        assert (
            message.transforms[0].timestamp.seconds * 10**9
            + (message.transforms[0].timestamp.nanos)
            == t_ns
        )
        table = transform_table(message)
        assert list(table) == list(FRAMES)
        for frame, pose in table.items():
            expected = row[pose_columns(frame)].to_numpy(float)
            np.testing.assert_allclose(pose, expected, rtol=0, atol=1e-9, err_msg=frame)
            assert abs(np.linalg.norm(pose[3:]) - 1.0) < 1e-12


def test_transforms_place_the_bodies_where_the_plant_reports_its_com_and_platform(evaluated):
    """Independent of the pose columns: the mass-weighted body positions of the log are the
    plant's COM output, and the platform rotation is Rx(roll)·Ry(pitch) of its body angles."""
    _, series, messages = evaluated
    geo = standing_geometry()
    masses = {name: b.mass for name, b in geo.bodies.items()}
    total = sum(masses.values())
    for i in np.linspace(0, len(series) - 1, 10).round().astype(int):
        row = series.iloc[i]
        table = transform_table(messages[TF_TOPIC][i][1])
        R_p = quaternion_matrix(table["platform"][3:])
        com_world = sum(m * table[name][:3] for name, m in masses.items()) / total
        com = R_p.T @ (com_world - table["platform"][:3])
        expected = row[["plant_com_x_m", "plant_com_y_m", "plant_com_z_m"]].to_numpy(float)
        np.testing.assert_allclose(com, expected, rtol=0, atol=1e-9)
        a, b = row["plant_platform_body_roll_rad"], row["plant_platform_body_pitch_rad"]
        Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
        np.testing.assert_allclose(R_p, Rx @ Ry, rtol=0, atol=1e-9)
        # the loaded FSR points of the feet lie on the platform (contact compression only)
        for name in FSRS:
            foot = table[name[0] + "Foot"]
            p = quaternion_matrix(foot[3:]) @ geo.fsr_local[name] + foot[:3]
            z = (R_p.T @ (p - table["platform"][:3]))[2]
            if row[f"plant_fsr_{name}_N"] > 1.0:
                assert abs(z) < 1e-3, (name, z)


class _PlantReader:
    """An observer reading every body's pose straight from the Exudyn plant."""

    every = 1

    def __init__(self, plant):
        self.plant = plant
        self.rows = []

    def record(self, t):
        h = self.plant.handles
        nodes = {"platform": h.platform_node, **h.body_nodes}
        out = h.mbs.GetNodeOutput
        self.rows.append(
            {
                name: (
                    np.array(out(node, exu.OutputVariableType.Position)),
                    np.array(out(node, exu.OutputVariableType.RotationMatrix)).reshape(3, 3),
                )
                for name, node in nodes.items()
            }
        )

    def clear(self):
        self.rows = []


class _CheckedTrial(PoseTrial):
    def build(self, scenario, seed):
        m, duration = super().build(scenario, seed)
        self.reader = _PlantReader(self.plant)
        m.observers.append(self.reader)
        return m, duration


def test_every_transform_equals_the_pose_read_from_the_plant():
    trial = _CheckedTrial("ankle-pd")
    try:
        result = trial.run(Scenario(fx=0.1, fy=0.05, mx=10, my=15, duration=1.0), seed=1)
    finally:
        trial.close()
    import io

    data = trial_mcap_bytes(result.timeseries, result.summary, "checked")
    tf = decoded(io.BytesIO(data))[TF_TOPIC]
    rows = trial.reader.rows
    assert len(tf) == len(rows) == 101
    for i in np.linspace(0, len(rows) - 1, 10).round().astype(int):
        table = transform_table(tf[i][1])
        assert set(table) == set(rows[i])
        for name, (position, rotation) in rows[i].items():
            np.testing.assert_allclose(table[name][:3], position, rtol=0, atol=1e-9)
            R = quaternion_matrix(table[name][3:])
            np.testing.assert_allclose(R, rotation, rtol=0, atol=1e-9, err_msg=name)


def test_scene_names_every_body_once_and_draws_fsr_and_cop(evaluated):
    _, series, messages = evaluated
    robot = messages[ROBOT_TOPIC]
    assert len(robot) == 1 and robot[0][0] == 0
    ids = [e.id for e in robot[0][1].entities]
    assert sorted(ids) == sorted(FRAMES) and len(ids) == len(set(ids)) == 12
    for entity in robot[0][1].entities:
        assert entity.frame_id == entity.id and entity.frame_locked
        sizes = [(c.size.x, c.size.y, c.size.z) for c in entity.cubes]
        assert sizes and all(min(s) > 0.005 for s in sizes), entity.id
    # a thigh is drawn as long as the URDF's thigh (0.100 m), give or take its width
    thigh = next(e for e in robot[0][1].entities if e.id == "LThigh").cubes[0]
    assert 0.09 < thigh.size.z < 0.12

    markers = messages[MARKERS_TOPIC]
    assert len(markers) == len(series)
    i = len(series) // 2
    row = series.iloc[i]
    by_id = {e.id: e for e in markers[i][1].entities}
    assert set(by_id) == {"fsr_L", "fsr_R", "cop"}
    for side in "LR":
        forces = [row[f"plant_fsr_{n}_N"] for n in FSRS if n[0] == side]
        diameters = [s.size.x for s in by_id[f"fsr_{side}"].spheres]
        assert by_id[f"fsr_{side}"].frame_id == f"{side}Foot"
        assert len(diameters) == 4
        assert np.argsort(forces).tolist() == np.argsort(diameters).tolist()
    cop = by_id["cop"]
    assert cop.frame_id == "platform"
    centres = sorted((round(s.pose.position.x, 12), round(s.pose.position.y, 12))
                     for s in cop.spheres)  # fmt: skip
    expected = sorted(
        (round(row[x], 12), round(row[y], 12))
        for x, y in (
            ("plant_cop_x_m", "plant_cop_y_m"),
            ("sensors_cop_x_m", "sensors_cop_y_m"),
            ("cop_x_desired_m", "cop_y_desired_m"),
        )
    )
    assert centres == expected
    (region,) = cop.lines
    xs = sorted({round(p.x, 9) for p in region.points})
    ys = sorted({round(p.y, 9) for p in region.points})
    assert xs == [round(row["cop_x_desired_m"] + d, 9) for d in (-0.005, 0.005)]
    assert ys == [round(row["cop_y_desired_m"] + d, 9) for d in (-0.010, 0.010)]


def test_the_log_keeps_its_json_channels_and_names_foxglove_schemas(evaluated):
    log, series, _ = evaluated
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(CHANNELS) | set(SCENE_TOPICS)
    for topic, name in (
        (TF_TOPIC, FrameTransforms.DESCRIPTOR.full_name),
        (ROBOT_TOPIC, SceneUpdate.DESCRIPTOR.full_name),
        (MARKERS_TOPIC, SceneUpdate.DESCRIPTOR.full_name),
    ):
        schema = summary.schemas[channels[topic].schema_id]
        assert (schema.name, schema.encoding) == (name, "protobuf")
        assert channels[topic].message_encoding == "protobuf"
    for topic in CHANNELS:
        assert channels[topic].message_encoding == "json"
        assert summary.statistics.channel_message_counts[channels[topic].id] == len(series)
