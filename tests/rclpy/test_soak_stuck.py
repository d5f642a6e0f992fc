"""The stuck reader for long enough to fill the node's writer window (scripts/soak.py, 6 minutes).

A reliable RustDDS writer lets at most 8192 samples go unacknowledged by its slowest reliable
reader; its KEEP_LAST depth does not replace them (src/ros/out_pub.rs has the reading). The
soak's stuck reader (keep-all, never spun) acknowledges until its rmw history is full and then
nothing, so the node's /loads writer fills up about 264 s after that reader starts (measured
2026-12-18: 5000 + 8192 samples at 50 Hz). The 3-minute soak (test_soak.py) has the reader for
its last 18 s only and cannot get there; the 60-minute soak got there and lost 4165 /loads
messages at the healthy subscriber. This test starts the stuck reader 10 s after the handshake,
leaves it running but never spun until 320 s, then stops the process (SIGSTOP) until the end at
360 s, and asserts that the healthy subscriber lost nothing and kept 95 % of 50 Hz, and that the
node did replace its writer (otherwise the window never filled and the test proved nothing).
Wall time: about 6.5 min, so it is left out of the README's test command (CI must stay well under
30 min on 2 cores) and runs with SLOSH_LONG_TESTS=1:

    SLOSH_LONG_TESTS=1 scripts/netns.sh .venv/bin/python -m pytest -q tests/rclpy/test_soak_stuck.py

Filling the window faster with a higher output rate (soak.py --output-rate 250: full at ~63 s) was
tried on 2026-12-18: the renewals happened and nothing was lost, but the node at 250 outputs/s on
a loaded 2-core machine fell behind (lag 7.7 s), so that form cannot be a test. Run only through
scripts/netns.sh.
"""

import os

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("SLOSH_LONG_TESTS") != "1",
                                reason="6.5 min; set SLOSH_LONG_TESTS=1 (module docstring)")

from test_soak import assert_criterion, run_soak

MINUTES = 6.0
STUCK_AT, FREEZE_AT = 10.0, 320.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return run_soak(tmp_path_factory, "soak_stuck", MINUTES, "--faults", "stuck", "--stuck-at", str(STUCK_AT),
                    "--stuck-freeze-at", str(FREEZE_AT))


@pytest.mark.parametrize("name", ["zero_lost_outputs", "fault_stuck", "bag_decodes_with_two_readers", "node_exit"])
def test_stuck_criterion(run, name):
    assert_criterion(run, name)


def test_the_window_filled_and_the_writer_was_renewed(run):
    stuck = next(f for f in run["faults"] if f["fault"] == "stuck")
    print(stuck["node_response"])
    assert stuck["renewals"] >= 1, "no writer renewal: the stuck reader never filled the window, nothing was tested"
    assert "new writer, matched" in run["node_log"]
