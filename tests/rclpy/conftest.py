"""Shared setup for the rclpy tests.

These tests open DDS participants, and DDS discovery multicasts by default. They must therefore run
inside a loopback-only network namespace: start pytest through `scripts/netns.sh`, e.g.

    scripts/netns.sh python -m pytest -q tests/rclpy

The guard below refuses to run anywhere else, before any test module (and so rclpy) is imported.
"""

import itertools
import os
import socket

import pytest

HOW_TO_RUN = "run them as: scripts/netns.sh python -m pytest tests/rclpy"


def _network_interfaces():
    # socket.if_nameindex() asks the kernel about *this process's* network namespace.
    # (/sys/class/net is no good: it shows the namespace that mounted /sys, i.e. the host's.)
    return sorted(name for _, name in socket.if_nameindex())


def pytest_configure(config):
    # lark-parser 0.12 (pulled in by the rosidl wheels) imports deprecated sre_* modules: not ours.
    config.addinivalue_line(
        "filterwarnings", "ignore:module 'sre_:DeprecationWarning"
    )
    interfaces = _network_interfaces()
    if interfaces != ["lo"]:
        pytest.exit(
            "refusing to run the rclpy tests outside a loopback-only network namespace "
            f"(interfaces here: {', '.join(interfaces)}); DDS traffic must not leave the machine; "
            + HOW_TO_RUN,
            returncode=2,
        )
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        pytest.exit(
            "ROS_AUTOMATIC_DISCOVERY_RANGE is not LOCALHOST; " + HOW_TO_RUN, returncode=2
        )


# Each test gets its own DDS domain, so endpoints left over from an earlier test (RustDDS keeps
# them ~50 s after its process exits) never show up in the next one. Ids stay <= 100: higher ones
# map to ports that collide with the ephemeral range.
_BASE_DOMAIN = int(os.environ.get("SLOSH_TEST_DOMAIN_BASE", "10"))
_domain_ids = itertools.cycle(range(_BASE_DOMAIN, 101))


def next_domain_id():
    """The next unused domain id of this session (for fixtures wider than one test)."""
    return next(_domain_ids)


@pytest.fixture
def ros_domain_id(monkeypatch):
    """A fresh ROS_DOMAIN_ID for this test, also exported for child processes it starts."""
    domain_id = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    return domain_id


@pytest.fixture
def rclpy_context(ros_domain_id):
    """An initialised rclpy Context of its own on the test's domain; shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        context.try_shutdown()
