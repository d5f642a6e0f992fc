"""`slosh_node --ros-args ... --print-params` prints the resolved parameters as a
`ros2 param dump`-style file and exits before any DDS traffic (issue 18, item 4); the file
round-trips through `--params-file`."""

import pathlib
import subprocess

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
NODE = ROOT / "target" / "release" / "slosh_node"


def print_params(*ros_args):
    return subprocess.run([str(NODE), "--ros-args", *ros_args, "--print-params"], capture_output=True,
                          text=True, timeout=60)


def test_print_params_round_trips_through_params_file(tmp_path):
    first = print_params("--params-file", str(ROOT / "config" / "molin_roll.yaml"), "-p", "run.output_rate:=20.0",
                         "-p", "linear.damping:=[0.01]")
    assert first.returncode == 0, first.stderr
    doc = yaml.safe_load(first.stdout)
    assert list(doc) == ["/slosh_node"]
    p = doc["/slosh_node"]["ros__parameters"]
    assert p["run"]["output_rate"] == 20.0 and p["solver"]["dx"] == 0.02
    assert p["linear"] == {"enabled": True, "modes": 4, "damping": [0.01]}
    assert p["motion"]["roll"]["frequency"] == 1.83 and p["layers"]["density"] == [780.0, 1000.0, 1300.0]
    dumped = tmp_path / "dump.yaml"
    dumped.write_text(first.stdout)
    second = print_params("--params-file", str(dumped))
    assert second.returncode == 0, second.stderr
    assert yaml.safe_load(second.stdout) == doc
    # a namespace and a node name give the fully qualified name, and the file still applies
    third = print_params("-r", "__ns:=/tank2", "-r", "__node:=wash", "--params-file", str(dumped))
    assert third.returncode == 0, third.stderr
    assert yaml.safe_load(third.stdout) == {"/tank2/wash": doc["/slosh_node"]}


def test_print_params_refuses_a_bad_value():
    bad = print_params("-p", "solver.dx:=-1.0")
    assert bad.returncode == 2 and "solver.dx" in bad.stderr and bad.stdout == ""
