#!/usr/bin/env bash
# Usage: scripts/netns.sh CMD [ARGS...]
# Runs CMD in a private network namespace that has only loopback, so DDS discovery (multicast by
# default) and all other DDS traffic can never leave this machine. Every process of the project
# that opens a DDS participant (slosh_node, rclpy tests, replay tools) is started through this.
# Processes started together in one call share the namespace and discover each other over lo;
# separate calls are isolated from each other. Needs root (or user namespaces) for `unshare -n`.
set -euo pipefail

if (($# == 0)); then
  echo "usage: $0 CMD [ARGS...]" >&2
  exit 2
fi

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export SLOSH_ROOT=$ROOT

# The inner script gets CMD as "$@" (after the `netns` placeholder for $0), so arguments keep
# their quoting. `exec` leaves CMD as the namespace's main process: signals and exit code pass through.
exec unshare -n -- bash -c '
  set -euo pipefail
  ip link set lo up
  # Belt and braces inside the namespace: rclpy (Kilted) honours the first, the Rust node both.
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  export ROS_LOCALHOST_ONLY=1
  export ROS_DISTRO=kilted
  if [ -f "$SLOSH_ROOT/.venv/slosh_env.sh" ]; then
    set +u; . "$SLOSH_ROOT/.venv/slosh_env.sh"; set -u
  fi
  exec "$@"
' netns "$@"
