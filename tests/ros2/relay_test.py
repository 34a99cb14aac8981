#!/usr/bin/env python3
"""The decisions of examples/ros2/cdpr_teleop_relay.py, without ROS (its rclpy part is
imported only when run). Exit status 1 on a failed check. Run by tests/ros2_node.rs."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "ros2"))
from cdpr_teleop_relay import Relay  # noqa: E402


def check(cond, what):
    if not cond:
        print(f"FAIL: {what}")
        sys.exit(1)


r = Relay(watchdog_s=0.2, retry_s=1.0)
# The first twist asks for control and is not forwarded (nobody holds control yet).
check(r.on_twist(0.0) == (True, False), "first twist asks, does not forward")
# While the answer is pending: no second request, nothing forwarded.
check(r.on_twist(0.05) == (False, False), "pending: no second ask")
r.on_reply(True, 0.06)
check(r.on_twist(0.10) == (False, True), "granted: forwarded")
check(r.on_twist(0.15) == (False, True), "a steady stream keeps flowing")
# A pause longer than the core's watchdog: the robot stopped; the resumed stream asks
# again and waits for the answer.
check(r.on_twist(0.60) == (True, False), "resumed after the watchdog: ask again")
r.on_reply(False, 0.61)
check(r.on_twist(0.65) == (False, False), "refused: no new request for a while")
check(r.on_twist(1.50) == (False, False), "still backing off")
check(r.on_twist(1.65) == (True, False), "then asks again")
r.on_reply(True, 1.66)
check(r.on_twist(1.70) == (False, True), "granted again")
print("ok")
