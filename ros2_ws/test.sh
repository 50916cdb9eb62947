#!/usr/bin/env bash
# Set up everything (ros2_ws/setup.sh), then run every test: tests/ and src/*/test.
# As root, the tests run in a private network namespace that has only loopback,
# so no packet can leave the machine; DDS discovery is LOCALHOST in any case.
# Extra arguments go to pytest (e.g. -k estimator, -m "not slow").
set -eo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
bash "$here/setup.sh"
# shellcheck disable=SC1091
source "$here/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$repo"
run=(python -m pytest "$@")
set +e
if [ "$(id -u)" = 0 ] && unshare -n true 2>/dev/null; then
    echo "test.sh: running the tests in a private network namespace (loopback only)"
    unshare -n sh -c 'ip link set lo up && exec "$@"' sh "${run[@]}"
else
    echo "test.sh: not root or no unshare; running with LOCALHOST discovery only"
    "${run[@]}"
fi
rc=$?
set -e
if [ "$rc" = 5 ]; then
    echo "test.sh: pytest collected no tests: that is a failure" >&2
    exit 1
fi
exit "$rc"
