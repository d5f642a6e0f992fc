#!/usr/bin/env bash
# The project's test command (README "Run the tests"; .ci/run calls it).
# 0. cargo fmt --check and cargo clippy (all targets, -D warnings).
# 1. Rust unit tests and the physics validation suite (release build, ~minutes on 2 cores).
# 2. The ROS 2 test toolchain (rclpy wheels from PyPI, the slosh_msgs package built with
#    colcon) and the rclpy tests, inside a loopback-only network namespace.
set -euo pipefail
cd "$(dirname "$0")/.."
# 0. Formatting and lints (clippy clean, warnings are errors).
cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
cargo test --release
# the binaries the rclpy tests start (slosh run --record, target/release/slosh_node)
cargo build --release
bash scripts/setup_test_env.sh
scripts/netns.sh .venv/bin/python -m pytest -q -rxX tests/rclpy
