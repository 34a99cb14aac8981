#!/usr/bin/env python3
"""A ROS 2 node (rclpy) that lets an unchanged teleop node -- teleop_twist_joy,
teleop_twist_keyboard, a planner -- drive a cdpr robot.

cdpr binds control to the ROS 2 process that called `acquire_control` (docs/ros2.md):
only that process's `cmd_vel` moves the robot. teleop_twist_joy cannot call the service,
so this relay does, in its own process, and forwards what the teleop node publishes:

    ros2 launch teleop_twist_joy teleop-launch.py joy_vel:=/cdpr_teleop/cmd_vel
    python3 examples/ros2/cdpr_teleop_relay.py --namespace /cdpr/creator

It takes control when twists start arriving, and again when they resume after the core's
command watchdog stopped the robot (no twist for 0.2 s): a resumed stream is the operator
acting again (teleop_twist_joy publishes only while its deadman button is held). It
forwards nothing until control is granted, and releases control when it exits.
The decisions are in `Relay` (no ROS needed: tests/ros2/relay_test.py checks them).
"""

import argparse
import sys

# The core's command watchdog (cdpr_model::control::safety, command_timeout_ns): after this
# long without a twist the robot has stopped and control must be taken again.
WATCHDOG_S = 0.2
# After a refusal (someone else holds control), ask again no sooner than this: a 50 Hz
# joystick must not turn into 50 control requests a second.
RETRY_S = 1.0


class Relay:
    """What to do with each twist. `now` is in seconds on any monotonic clock."""

    def __init__(self, watchdog_s=WATCHDOG_S, retry_s=RETRY_S):
        self.watchdog_s = watchdog_s
        self.retry_s = retry_s
        self.holding = False
        self.asking = False
        self.last = None
        self.refused_at = None

    def on_twist(self, now):
        """Returns (ask_for_control, forward)."""
        resumed = self.last is not None and now - self.last > self.watchdog_s
        self.last = now
        if resumed:
            self.holding = False
        backing_off = self.refused_at is not None and now - self.refused_at < self.retry_s
        ask = not self.holding and not self.asking and not backing_off
        if ask:
            self.asking = True
        return ask, self.holding

    def on_reply(self, success, now):
        """The answer to acquire_control, arrived at `now`."""
        self.asking = False
        self.holding = bool(success)
        self.refused_at = None if success else now


def main():
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/cdpr/creator", help="the robot's ROS 2 namespace")
    ap.add_argument("--input", default="/cdpr_teleop/cmd_vel", help="where the teleop node publishes")
    args, ros_args = ap.parse_known_args()

    rclpy.init(args=[sys.argv[0], *ros_args])
    node = Node("cdpr_teleop_relay")
    relay = Relay()
    out = node.create_publisher(Twist, f"{args.namespace}/cmd_vel", 10)
    acquire = node.create_client(Trigger, f"{args.namespace}/acquire_control")
    release = node.create_client(Trigger, f"{args.namespace}/release_control")

    def granted(future):
        r = future.result()
        relay.on_reply(r is not None and r.success, node.get_clock().now().nanoseconds * 1e-9)
        node.get_logger().info(f"acquire_control: {r.message if r else 'no reply'}")

    def on_twist(msg):
        now = node.get_clock().now().nanoseconds * 1e-9
        ask, forward = relay.on_twist(now)
        if ask and not acquire.service_is_ready():
            node.get_logger().warn(f"{args.namespace}/acquire_control is not available (is `cdpr bridge --ros2` up?)")
            relay.on_reply(False, now)
        elif ask:
            acquire.call_async(Trigger.Request()).add_done_callback(granted)
        if forward:
            out.publish(msg)

    node.create_subscription(Twist, args.input, on_twist, 10)
    node.get_logger().info(f"relaying {args.input} -> {args.namespace}/cmd_vel")
    from rclpy.executors import ExternalShutdownException

    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # Best effort: if the context is already shut down the call fails, and the process's
        # exit removes its liveliness tokens, which stops the robot all the same.
        try:
            if relay.holding and release.service_is_ready():
                rclpy.spin_until_future_complete(node, release.call_async(Trigger.Request()), timeout_sec=1.0)
        except Exception:  # noqa: BLE001 -- shutting down either way
            pass
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
