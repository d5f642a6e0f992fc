"""Recordings of `slosh run --record` read back with two independent rosbag2 readers.

- Python `mcap` (chunk CRCs validated) + `mcap-ros2-support` decode every message with the schemas embedded in the file,
  and the values equal the run's own probes.csv / loads.csv (printed with 6 decimals: tolerance
  1e-6 absolute).
- `rosbags` opens the bag directory through metadata.yaml: its counts equal the file's, a typestore
  built only from the embedded schemas deserialises every message to the same values.
- The built-in standard schema texts match the installed Kilted interface definitions.
- kill -9 mid-run leaves a file that reads (non-seeking) up to its last complete chunk, with at
  least the messages its last metadata.yaml rewrite counted.

These need no DDS, but conftest.py runs every test here inside the loopback-only namespace.
"""

import csv
import math
import os
import pathlib
import signal
import subprocess
import time

import pytest
import yaml

from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parents[2]
SLOSH = pathlib.Path(os.environ.get("SLOSH_BIN", ROOT / "target" / "release" / "slosh"))
CONFIG = ROOT / "config" / "peer_sway.yaml"
TOL = 1e-6  # the CSV files carry 6 decimals

HEIGHTS = "/slosh/interface_heights"
LOADS = "/slosh/loads"


def run_slosh(tmp, duration, **kw):
    args = [str(SLOSH), "run", str(CONFIG), "--duration", str(duration), "--dx", "0.04",
            "--out", str(tmp / "out"), "--record", str(tmp / "bag"), "--quiet"]
    return subprocess.run(args, capture_output=True, text=True, timeout=120, **kw)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    if not SLOSH.exists():
        pytest.fail(f"{SLOSH} not built: run `cargo build --release` first")
    tmp = tmp_path_factory.mktemp("rec")
    # peer_sway (one water layer, sway) at dx = 0.04 m: 189 particles, stable, ~1 s of wall time
    res = run_slosh(tmp, 0.5)
    assert res.returncode == 0, res.stderr
    return tmp


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def close(a, b):
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= TOL


def test_mcap_ros2_decodes_everything_and_matches_the_csv(recorded):
    names, probes = read_csv(recorded / "out" / "probes.csv")
    _, loads = read_csv(recorded / "out" / "loads.csv")
    heights, wrenches = [], []
    with open(recorded / "bag" / "bag_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == "reliable" and qos[0]["depth"] == 10
        for schema, ch, msg, dec in reader.iter_decoded_messages():
            stamp_ns = dec.header.stamp.sec * 10**9 + dec.header.stamp.nanosec
            assert msg.log_time == msg.publish_time == stamp_ns
            assert dec.header.frame_id == "tank"
            (heights if ch.topic == HEIGHTS else wrenches).append(dec)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert "ros__parameters" in meta["slosh_config"]["config_yaml"]
    assert meta["slosh_recording"]["dropped_queue_full"] == "0"

    # one message per output sample / load sample, values equal to the CSV files
    assert len(heights) == len(probes) == 26
    assert len(wrenches) == len(loads) == 25
    for row, m in zip(probes, heights):
        assert abs(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - row[0]) <= TOL
        values = [e for p in m.probes for e in p.elevation]
        assert [f"{p.name}/{i}" for p in m.probes for i in p.interfaces] == names[1:]
        assert all(close(a, b) for a, b in zip(values, row[1:])), (values, row)
        for p in m.probes:
            assert list(p.found) == [not math.isnan(e) for e in p.elevation]
            assert list(p.rest_level) == [0.3]
    for row, w in zip(loads, wrenches):
        got = [w.header.stamp.sec + w.header.stamp.nanosec * 1e-9,
               w.wrench.force.x, w.wrench.force.z, w.wrench.torque.y]
        assert all(abs(a - b) <= TOL * max(1.0, abs(b)) for a, b in zip(got, row)), (got, row)
        assert w.wrench.force.y == 0.0 and w.wrench.torque.x == 0.0 and w.wrench.torque.z == 0.0


def test_rosbags_reads_the_bag_directory_with_embedded_schemas(recorded):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    # reference values from the first reader
    with open(recorded / "bag" / "bag_0.mcap", "rb") as f:
        ref = [(ch.topic, msg.log_time, dec) for _, ch, msg, dec in
               make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]

    store = get_typestore(Stores.EMPTY)  # nothing but what the bag brings
    with Reader(recorded / "bag") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {HEIGHTS: 26, LOADS: 25}
        assert reader.message_count == 51
        for c in reader.connections:
            assert c.ext.serialization_format == "cdr"
            assert c.ext.offered_qos_profiles[0].depth == 10
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        got = []
        for conn, timestamp, raw in reader.messages():
            got.append((conn.topic, timestamp, store.deserialize_cdr(raw, conn.msgtype)))
    assert len(got) == len(ref)
    for (t1, ts1, a), (t2, ts2, b) in zip(sorted(got, key=lambda x: (x[1], x[0])),
                                          sorted(ref, key=lambda x: (x[1], x[0]))):
        assert (t1, ts1) == (t2, ts2)
        if t1 == LOADS:
            assert (a.wrench.force.x, a.wrench.force.z, a.wrench.torque.y) == (
                b.wrench.force.x, b.wrench.force.z, b.wrench.torque.y)
        else:
            for pa, pb in zip(a.probes, b.probes):
                assert pa.name == pb.name and pa.x == pb.x
                assert [float(v) for v in pa.elevation] == [float(v) for v in pb.elevation]


def test_a_split_bag_reads_across_its_files(tmp_path):
    # record.max_bagfile_duration 1 s (log time = simulated time offline): 2.5 s of the Molin tank
    # at rest at dx 0.04 gives three files. Each is complete on its own for the mcap reader (CRCs
    # checked); rosbags reads the bag through metadata.yaml's file list; both see every message once.
    cfg = yaml.safe_load((ROOT / "config" / "molin_rest.yaml").read_text())
    cfg["slosh_node"]["ros__parameters"]["record"] = {"max_bagfile_duration": 1.0}
    cfg_path = tmp_path / "split.yaml"
    cfg_path.write_text(yaml.safe_dump(cfg))
    args = [str(SLOSH), "run", str(cfg_path), "--duration", "2.5", "--dx", "0.04",
            "--out", str(tmp_path / "out"), "--record", str(tmp_path / "bag"), "--quiet"]
    res = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    bag = tmp_path / "bag"
    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"]
    per_file, stamps, firsts = [], [], []
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
            summary = reader.get_summary()
            assert {c.topic for c in summary.channels.values()} == {HEIGHTS, LOADS}
            # in file order, which is write order
            times = [msg.log_time for _, _, msg, _ in reader.iter_decoded_messages(log_time_order=False)]
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "ros__parameters" in meta["slosh_config"]["config_yaml"]
        assert summary.statistics.message_count == len(times) > 0
        # rosbag2's rule: a file spans at most 1 s from its earliest message, and the next file
        # starts with the first message more than 1 s after that (1 us of slack: the two
        # topics' stamps of one output time differ by rounding, a few ns)
        assert max(times) - min(times) <= 10**9 + 1000, (path, min(times), max(times))
        assert not firsts or times[0] - firsts[-1] > 10**9 - 1000, (path, times[0], firsts[-1])
        firsts.append(min(times))
        per_file.append(len(times))
        stamps += times
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == [f.name for f in files]
    assert [f["message_count"] for f in info["files"]] == per_file
    assert info["message_count"] == sum(per_file)

    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        assert reader.message_count == sum(per_file)
        got = sorted(t for _, t, _ in reader.messages())
    assert got == sorted(stamps)
    # 2.5 s at 50 Hz: heights at 0, 0.02, ..., 2.5 s and loads after each step interval
    assert len(stamps) == 126 + 125


def _fields(text):
    """Field and constant lines of a .msg text, comments and blank lines left out."""
    return [line.split("#", 1)[0].strip() for line in text.splitlines()
            if line.split("#", 1)[0].strip()]


def test_builtin_schemas_match_the_installed_definitions():
    share = pathlib.Path(os.environ.get("VIRTUAL_ENV", ROOT / ".venv")) / "share"
    checked = 0
    for path in sorted((ROOT / "src" / "record" / "msg").glob("*/*.msg")):
        pkg, name = path.parent.name, path.stem
        installed = share / pkg / "msg" / f"{name}.msg"
        if pkg == "tf2_msgs":
            # no tf2_msgs wheel on PyPI; its one field is the well-known definition
            assert _fields(path.read_text()) == ["geometry_msgs/TransformStamped[] transforms"]
            continue
        assert installed.exists(), installed
        assert _fields(path.read_text()) == _fields(installed.read_text()), f"{pkg}/{name}"
        checked += 1
    assert checked >= 24


def test_kill_9_leaves_a_file_readable_up_to_its_last_chunk(tmp_path):
    # A run killed once metadata.yaml has been rewritten a few times (chunk interval 1 s). The
    # Molin tank at rest at its configured dx = 0.02 m stays stable (the coarse peer_sway run
    # diverges after ~1 s of simulation). It is asked for an hour of simulation, which no machine
    # finishes before the kill (this one runs it at RTF ~2, the kill comes after ~5 s of
    # wall time), and the test checks that it is still running when killed, so a run that ended
    # first fails here by name instead of as a missing truncation.
    args = [str(SLOSH), "run", str(ROOT / "config" / "molin_rest.yaml"), "--duration", "3600",
            "--out", str(tmp_path / "out"), "--record", str(tmp_path / "bag"), "--quiet"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    meta = tmp_path / "bag" / "metadata.yaml"
    counted = []
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and len(set(counted)) < 4:
            if meta.exists():
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                counted.append(info["message_count"])
            time.sleep(0.1)
        time.sleep(0.45)  # somewhere inside a chunk (wall time, against the 1 s chunk interval)
        assert proc.poll() is None, f"the run ended (code {proc.returncode}) before the kill"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["slosh.complete"] == "false"
    last_count = info["message_count"]
    assert last_count > 0

    times = {HEIGHTS: [], LOADS: []}
    error = None
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as f:
        try:
            for schema, ch, msg, dec in NonSeekingReader(
                    f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False):
                times[ch.topic].append(msg.log_time)
        except Exception as exc:  # the truncated end: no footer, maybe half a chunk
            error = exc
    n = sum(len(v) for v in times.values())
    assert n >= last_count, f"file holds {n}, metadata.yaml counted {last_count}"
    # contiguous from the start: every 20 ms of simulation time, nothing missing in between
    for topic, ts in times.items():
        steps = {b - a for a, b in zip(ts, ts[1:])}
        assert steps == {20_000_000}, (topic, sorted(steps)[:5])
    print(f"kill -9: {n} messages readable, metadata.yaml counted {last_count}, end: {error!r}")
