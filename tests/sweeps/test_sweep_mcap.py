"""MCAP trial logs read back with the mcap reader: channels, counts, clocks, schemas."""

from __future__ import annotations

import itertools
import json

import jsonschema
import pandas as pd
from cli_helpers import run_harness
from mcap.reader import make_reader

from harness.logs.mcap_log import CHANNELS
from harness.logs.scene import MARKERS_TOPIC, ROBOT_TOPIC, TF_TOPIC

# (f_x = 0, f_y = 0.05) stands for 3 s at 20°; (0, 0.1) falls.
TWO = ["--fx", "0", "--fy", "0.05,0.1", "--mx", "20", "--my", "20", "--seeds", "1",
       "--duration", "3", "--executor", "serial", "--quiet"]  # fmt: skip
STEP_NS = 10_000_000


def test_every_trial_log_reads_back_with_all_channels(tmp_path):
    out = tmp_path / "all"
    result = run_harness("bandwidth", *TWO, "--log-trials", "all", "--out", str(out))
    assert result.returncode == 0, result.stderr
    trials = pd.read_csv(out / "trials.csv").set_index("trial_id")
    logs = sorted((out / "logs").glob("*.mcap"))
    assert [p.stem for p in logs] == sorted(trials.index)
    for path in logs:
        row = trials.loc[path.stem]
        n = round(row["end_time_s"] / 0.01) + 1  # the start and every step
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            channels = {c.topic: c for c in summary.channels.values()}
            # the JSON channels and the 3-D scene (tests/logs/test_trial_scene.py reads that)
            assert set(channels) == {*CHANNELS, TF_TOPIC, ROBOT_TOPIC, MARKERS_TOPIC}
            counts = {
                c.topic: summary.statistics.channel_message_counts[cid]
                for cid, c in summary.channels.items()
            }
            print(path.name, counts)
            assert counts == {**dict.fromkeys(CHANNELS, n), TF_TOPIC: n, MARKERS_TOPIC: n,
                              ROBOT_TOPIC: 1}  # fmt: skip
            schemas = {}
            for channel in channels.values():
                if channel.topic not in CHANNELS:
                    continue
                schema = summary.schemas[channel.schema_id]
                assert channel.message_encoding == "json"
                assert schema.encoding == "jsonschema"
                schemas[channel.topic] = json.loads(schema.data)
            times: dict[str, list[int]] = {}
            last: dict[str, dict] = {}
            for _, channel, message in reader.iter_messages(log_time_order=False):
                assert message.publish_time == message.log_time
                if channel.topic not in CHANNELS:
                    continue
                times.setdefault(channel.topic, []).append(message.log_time)
                decoded = json.loads(message.data)
                if len(times[channel.topic]) in (1, n):
                    jsonschema.validate(decoded, schemas[channel.topic])
                last[channel.topic] = decoded
            metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        for topic, stamps in times.items():
            assert stamps[0] == 0, topic
            assert all(b - a == STEP_NS for a, b in itertools.pairwise(stamps)), topic
            assert stamps[-1] == round(row["end_time_s"] * 1e9)
        assert metadata["trial"]["trial_id"] == path.stem
        assert metadata["trial"]["success"] == str(bool(row["success"]))
        fell = not row["success"]
        assert last["/flags"]["fallen"] is fell
        assert (last["/reward"]["reward"] == -10.0) is fell
        assert len(last["/joints/angle"]) == 10 and len(last["/fsr/raw"]) == 8


def test_only_failed_trials_are_logged_with_log_trials_failed(tmp_path):
    out = tmp_path / "failed"
    result = run_harness("bandwidth", *TWO, "--log-trials", "failed", "--out", str(out))
    assert result.returncode == 0, result.stderr
    trials = pd.read_csv(out / "trials.csv")
    failed = sorted(trials.loc[~trials["success"], "trial_id"])
    assert len(failed) == 1
    assert sorted(p.stem for p in (out / "logs").glob("*.mcap")) == failed
