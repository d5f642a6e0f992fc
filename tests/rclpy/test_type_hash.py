"""RIHS01 type hashes (REP 2011) of the recorder, checked against two independent computations.

- `slosh type-hashes` (the hashes the recorder writes) equals, for every built-in type, the
  `type_hashes` of the installed Kilted share JSON (where the package is installed) and rosbags'
  `hash_rihs01` over its own Kilted definitions; the slosh_msgs types also equal what rosidl's
  own generator (rosidl_adapter .msg → .idl, then rosidl_generator_type_description) computes
  from msg/msg/*.msg.
- A test package using every .msg form (constants, defaults, char/byte, bounded strings and
  wstrings, fixed / bounded / unbounded arrays, nested types, an empty message) hashes the same
  in slosh and rosidl's generator, and in rosbags without the wstring and char fields
  (rosbags 0.11.9 has no wstring, and hashes .msg `char` as CHAR where rosidl makes it uint8).
- An offline recording carries the same hashes in metadata.yaml (`type_description_hash`) and in
  each MCAP channel's metadata (`topic_type_hash`, where rosbag2's MCAP storage keeps it).

No DDS here, but conftest.py runs every test in tests/rclpy inside the loopback-only namespace.
"""

import contextlib
import io
import json
import os
import pathlib
import re
import subprocess

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

ROOT = pathlib.Path(__file__).resolve().parents[2]
SLOSH = pathlib.Path(os.environ.get("SLOSH_BIN", ROOT / "target" / "release" / "slosh"))
SHARE = pathlib.Path(os.environ.get("VIRTUAL_ENV", ROOT / ".venv")) / "share"
RIHS01 = re.compile(r"RIHS01_[0-9a-f]{64}")

# a package exercising every .msg form the parser handles
TEST_PKG = "hash_test_msgs"
TEST_MSGS = {
    "Feature": """\
# constants, defaults and comments are not hashed
uint8 MODE_A=1
string NAME = "x # y"
char c
byte b
bool flag true
float32 f 1.5  # default with a comment
string s "hi"
string<=8 bounded
wstring w
wstring<=3 bounded_w
float64[36] cov
uint8[] data
int16[<=4] few
string<=5[<=3] names
string[2] pair
Inner[] inners
Inner[2] two_inners
Empty nothing
std_msgs/Header header
builtin_interfaces/Time[<=2] stamps
""",
    "Inner": "string<=4[<=2] tags\nuint8[3] rgb\nint64 n\n",
    "Empty": "# no fields at all\n",
}


def slosh_hashes(*args):
    if not SLOSH.exists():
        pytest.fail(f"{SLOSH} not built: run `cargo build --release` first")
    res = subprocess.run([str(SLOSH), "type-hashes", *args], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    out = dict(line.split() for line in res.stdout.splitlines())
    assert all(RIHS01.fullmatch(h) for h in out.values()), out
    return out


def slosh_msgs_texts():
    return {f"slosh_msgs/msg/{p.stem}": p.read_text() for p in sorted((ROOT / "msg" / "msg").glob("*.msg"))}


def rosbags_store(extra):
    """rosbags' own Kilted definitions of the standard types, plus `extra` (name → .msg text)."""
    store = get_typestore(Stores.ROS2_KILTED)
    types = {}
    for name, text in extra.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def rosidl_hashes(tmp, package, texts):
    """Type hashes from rosidl's own generator (as colcon builds an interface package): each .msg
    converted to .idl by rosidl_adapter, then rosidl_generator_type_description with the installed
    share JSON files of the dependencies."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    pkg_dir = tmp / package
    (pkg_dir / "msg").mkdir(parents=True)
    idl_root = tmp / "idl"
    (idl_root / "msg").mkdir(parents=True)
    tuples = []
    for name, text in texts.items():
        stem = name.rsplit("/", 1)[1]
        (pkg_dir / "msg" / f"{stem}.msg").write_text(text)
        with contextlib.redirect_stdout(io.StringIO()):  # it prints what it reads and writes
            convert_msg_to_idl(pkg_dir.resolve(), package, pathlib.Path("msg") / f"{stem}.msg", idl_root / "msg")
        tuples.append(f"{idl_root}:msg/{stem}.idl")
    args = {
        "package_name": package,
        "output_dir": str(tmp / "generated"),
        "idl_tuples": tuples,
        "include_paths": [f"{p}:{SHARE / p}" for p in ("std_msgs", "builtin_interfaces")],
    }
    (tmp / "args.json").write_text(json.dumps(args))
    out = {}
    for path in generate_type_hash(str(tmp / "args.json")):
        first = json.loads(pathlib.Path(path).read_text())["type_hashes"][0]
        out[first["type_name"]] = first["hash_string"]
    return out


def test_builtin_types_match_installed_rosbags_and_rosidl(tmp_path):
    ours = slosh_hashes()
    assert len(ours) == 27, sorted(ours)
    store = rosbags_store(slosh_msgs_texts())
    installed = 0
    for name, h in ours.items():
        assert h == store.hash_rihs01(name), f"{name}: slosh {h}, rosbags {store.hash_rihs01(name)}"
        pkg, _, typ = name.split("/")
        ref = SHARE / pkg / "msg" / f"{typ}.json"
        if ref.exists():
            want = json.loads(ref.read_text())["type_hashes"][0]
            assert want["type_name"] == name
            assert h == want["hash_string"], f"{name}: slosh {h}, installed {want['hash_string']}"
            installed += 1
    # all but tf2_msgs and slosh_msgs (no installed package) have an installed reference
    assert installed == 24
    generated = rosidl_hashes(tmp_path, "slosh_msgs", slosh_msgs_texts())
    assert set(generated) == {"slosh_msgs/msg/ProbeHeights", "slosh_msgs/msg/InterfaceHeights"}
    for name, h in generated.items():
        assert ours[name] == h, f"{name}: slosh {ours[name]}, rosidl {h}"
    print(f"{len(ours)} types: equal to rosbags; {installed} to the installed JSON; slosh_msgs to rosidl")


def hash_package(tmp, texts):
    args = []
    for name, text in texts.items():
        path = tmp / f"{name.rsplit('/', 1)[1]}.msg"
        path.write_text(text)
        args += ["--msg", f"{name}={path}"]
    return slosh_hashes(*args)


def test_every_msg_form_matches_rosbags_and_rosidl(tmp_path):
    texts = {f"{TEST_PKG}/msg/{k}": v for k, v in TEST_MSGS.items()}
    (tmp_path / "all").mkdir()
    ours = hash_package(tmp_path / "all", texts)
    generated = rosidl_hashes(tmp_path / "rosidl", TEST_PKG, texts)
    for name in texts:
        assert ours[name] == generated[name], f"{name}: slosh {ours[name]}, rosidl {generated[name]}"
    # rosbags 0.11.9 differs from rosidl in three .msg forms, so the rosbags comparison leaves
    # them out: no wstring (`wstring<=N` does not parse, `wstring` is taken for a nested type),
    # and `char` hashed as FIELD_TYPE_CHAR (13) where rosidl_adapter maps .msg char to uint8 (3)
    # (checked: with `char c`, slosh and rosidl agree and rosbags does not)
    left_out = ("wstring w\n", "wstring<=3 bounded_w\n", "char c\n")
    assert all(w in texts[f"{TEST_PKG}/msg/Feature"] for w in left_out)
    for w in left_out:
        texts = {k: v.replace(w, "") for k, v in texts.items()}
    (tmp_path / "rosbags").mkdir()
    ours = hash_package(tmp_path / "rosbags", texts)
    store = rosbags_store(texts)
    for name in texts:
        assert ours[name] == store.hash_rihs01(name), f"{name}: slosh {ours[name]}, rosbags {store.hash_rihs01(name)}"


def test_recording_carries_the_hashes(tmp_path):
    ours = slosh_hashes()
    res = subprocess.run(
        [str(SLOSH), "run", str(ROOT / "config" / "peer_sway.yaml"), "--duration", "0.1", "--dx", "0.04",
         "--out", str(tmp_path / "out"), "--record", str(tmp_path / "bag"), "--quiet"],
        capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    store = rosbags_store(slosh_msgs_texts())
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    assert set(topics) == {"/slosh/interface_heights", "/slosh/loads"}
    for t in topics.values():
        assert t["type_description_hash"] == ours[t["type"]] == store.hash_rihs01(t["type"]), t
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    assert len(summary.channels) == 2
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert ch.metadata["topic_type_hash"] == topics[ch.topic]["type_description_hash"], ch.topic
        # the hash is of the embedded definition: rosbags from the schema text alone agrees
        embedded = get_typestore(Stores.EMPTY)
        embedded.register(get_types_from_msg(schema.data.decode(), schema.name))
        assert embedded.hash_rihs01(schema.name) == ch.metadata["topic_type_hash"], ch.topic
