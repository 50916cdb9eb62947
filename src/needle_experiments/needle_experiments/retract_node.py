"""
retract: back the needle out along its path, no rotation, to an insertion depth.

    retract [DEPTH] [--speed M/S] [--wait S]

DEPTH [m]: the insertion joint position to stop at; default the one at which
the latest registration (/tracker/registration) was taken, else 0. Publishes
NeedleCommand on /needle/command as the controller does (COMMAND QoS, stamped
now) every 20 ms: u1 = -speed (default 2 mm/s, at most 5 mm/s), u2 = 0,
watching the insertion joint on /joint_states; commands zero at the
depth (``retraction.Retraction``). The controller stands aside while another
node publishes commands (no idle zeros, goals refused NOT_READY): retract
needs the controller running, hears its command publisher and waits until
its commands have stopped, and refuses to start while a Steer goal is active
(/controller/status STEERING or HOLDING) or the drives are not enabled
(/robot/driver_status). It stops (zero command) as soon as the joint states
or the controller's status go stale, the drives are disabled, a goal becomes
active, another node's command appears, or it takes much longer than it
should; Ctrl-C (SIGINT, SIGTERM) stops the needle before exiting.

Exit status: 0 at the depth (or there already); 1 stopped before it; 2 bad
arguments; 3 refused at the start (nothing moved).
"""
import argparse
import collections
import math
import sys
import time

from needle_bag_tools.cli_node import run_tool, split_ros_args
from needle_common import topics
from needle_common.qos import COMMAND, LATCHED, STREAM
from needle_steering_msgs.msg import ControllerStatus, DriverStatus, NeedleCommand, Registration
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .retraction import DEFAULT_SPEED, MAX_SPEED, Retraction, speed_problem

OK, STOPPED, BAD_ARGUMENTS, REFUSED = range(4)
PERIOD = 0.02           # [s] between commands (the driver zeroes after its command_timeout, 0.1 s)
JOINT_TIMEOUT = 0.2     # [s] without a joint state: stop
DRIVER_TIMEOUT = 0.5    # [s] without a driver status (10 Hz): stop
STATUS_TIMEOUT = 0.5    # [s] without a controller status (at its rate, 100 Hz): stop
CONTROLLER = 'needle_controller'
QUIET = 0.3             # [s] without another node's command before moving
SETTLE = 0.3            # [s] of zero commands at the end
ACTIVE = (ControllerStatus.STATE_STEERING, ControllerStatus.STATE_HOLDING)
MM = 1e3


def parse_args(args):
    """Return the tool's options; exit 2 (argparse) on bad ones."""
    p = argparse.ArgumentParser(
        prog='retract', description=__doc__.split('\n\n')[0],
        epilog='exit status: 0 at the depth, 1 stopped before it, 2 bad arguments, 3 refused')
    p.add_argument('depth', nargs='?', type=float,
                   help='insertion joint position to stop at [m] (default: where the latest '
                        'registration was taken, else 0)')
    p.add_argument('--speed', type=float, default=DEFAULT_SPEED,
                   help=f'retraction speed [m/s] (default {DEFAULT_SPEED:g}, '
                        f'at most {MAX_SPEED:g})')
    p.add_argument('--wait', type=float, default=5.0,
                   help='seconds to wait for the joint states, the statuses, the controller')
    opts = p.parse_args(args)
    why = speed_problem(opts.speed)
    if why:
        p.error(why)
    if opts.depth is not None and not math.isfinite(opts.depth):
        p.error(f'depth {opts.depth!r} m: must be finite')
    return opts


def _say(text):
    print(f'retract: {text}', flush=True)


class Retract(Node):
    """Waits for the graph, then retracts; ``done`` and ``exit_code`` tell run_tool the end."""

    def __init__(self, opts):
        super().__init__('retract', start_parameter_services=False)
        self.opts = opts
        self.done, self.exit_code = False, OK
        self._joint = None              # (receipt time, insertion joint [m])
        self._status = None             # (receipt time, latest ControllerStatus)
        self._driver = None             # (receipt time, latest DriverStatus)
        self._registration = None       # latest Registration
        self._own = collections.deque(maxlen=64)   # stamps of the commands sent here
        self._foreign = -math.inf       # receipt time of the latest command sent elsewhere
        self._rule = None
        self._phase, self._since = self._wait_graph, time.monotonic()
        self._moved = False             # a non-zero command went out
        self._start = self._last_print = self._limit = 0.0
        self._text = None               # what to say at the end of the settling
        self._quiet_from = 0.0          # when the silence on the command topic may count from
        self._pub = self.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, COMMAND)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, STREAM)
        self.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                                 lambda m: setattr(self, '_status', (time.monotonic(), m)), STREAM)
        self.create_subscription(DriverStatus, topics.DRIVER_STATUS,
                                 lambda m: setattr(self, '_driver', (time.monotonic(), m)), STREAM)
        self.create_subscription(Registration, topics.TRACKER_REGISTRATION,
                                 lambda m: setattr(self, '_registration', m), LATCHED)
        self._commands = self.create_subscription(NeedleCommand, topics.NEEDLE_COMMAND,
                                                  self._on_command, COMMAND)
        self.create_timer(PERIOD, lambda: self._phase(time.monotonic()))

    # ------------------------------------------------------------------ inputs

    def _on_joints(self, msg):
        if topics.INSERTION_JOINT in msg.name:
            i = list(msg.name).index(topics.INSERTION_JOINT)
            self._joint = (time.monotonic(), float(msg.position[i]))

    def _on_command(self, msg):
        if (msg.header.stamp.sec, msg.header.stamp.nanosec) not in self._own:
            self._foreign = time.monotonic()

    def _position(self, now):
        """Return the insertion joint [m], or None when its latest state is stale."""
        if self._joint is None or now - self._joint[0] > JOINT_TIMEOUT:
            return None
        return self._joint[1]

    def _unsafe(self, now):
        """Say why the needle must not move now ('' when it may)."""
        if self._position(now) is None:
            return f'no joint state on {topics.JOINT_STATES} for {JOINT_TIMEOUT:g} s'
        if self._driver is None or now - self._driver[0] > DRIVER_TIMEOUT:
            return f'no driver status on {topics.DRIVER_STATUS} for {DRIVER_TIMEOUT:g} s'
        if not self._driver[1].motion_enabled:
            return f'drives not enabled ({self._driver[1].reason or self._driver[1].lifecycle})'
        if self._status is None or now - self._status[0] > STATUS_TIMEOUT:
            return f'no controller status on {topics.CONTROLLER_STATUS} for {STATUS_TIMEOUT:g} s'
        if self._status[1].state in ACTIVE:
            return f'a Steer goal is active ({self._status[1].reason}): cancel it first'
        return ''

    # ------------------------------------------------------------------ phases

    def _next(self, phase, now):
        self._phase, self._since = phase, now

    def _wait_graph(self, now):
        """Until the joints, the driver, the controller and the registration (if any) are heard."""
        missing = []
        if self._position(now) is None:
            missing.append(f'joint states on {topics.JOINT_STATES}')
        if self._driver is None:
            missing.append(f'driver status on {topics.DRIVER_STATUS}')
        if self._status is None:
            missing.append(f'controller status on {topics.CONTROLLER_STATUS}')
        if (self.opts.depth is None and self._registration is None
                and self.count_publishers(topics.TRACKER_REGISTRATION)):
            missing.append(f'the latest registration on {topics.TRACKER_REGISTRATION}')
        if not missing:
            self._begin(now)
        elif now - self._since > self.opts.wait:
            self._end(REFUSED, f"refused: no {', '.join(missing)} within {self.opts.wait:g} s")

    def _begin(self, now):
        """Choose the depth and check that the needle may move."""
        if self.opts.depth is not None:
            target, where = self.opts.depth, 'as given'
        elif self._registration is not None:
            target, where = self._registration.insertion_joint, 'the latest registration'
        else:
            target, where = 0.0, 'no registration received'
        self._rule = Retraction(target, self.opts.speed)
        position = self._position(now)
        why = self._unsafe(now) or self._rule.problem(position)
        if why:
            self._end(REFUSED, f'refused: {why}')
        elif self._rule.reached(position):
            self._end(OK, f'at {position * MM:.1f} mm already '
                          f'(target {target * MM:.1f} mm, {where})')
        else:
            _say(f'retracting from {position * MM:.1f} mm to {target * MM:.1f} mm ({where}) at '
                 f'{self.opts.speed * MM:g} mm/s, no rotation')
            self._quiet_from = now
            self._next(self._wait_quiet, now)

    def _hears_every_commander(self):
        """
        Tell whether the command subscription hears every publisher, the controller's too.

        Before that, silence on the topic says nothing.
        """
        publishers = self.get_publishers_info_by_topic(topics.NEEDLE_COMMAND)
        return (any(p.node_name == CONTROLLER for p in publishers)
                and self._commands.get_publisher_count() >= len(publishers))

    def _wait_quiet(self, now):
        """Until no other node commanded for QUIET s since all are heard: the controller yields."""
        if not self._hears_every_commander():
            self._quiet_from = now
        if now - max(self._foreign, self._quiet_from) < QUIET:
            if now - self._since > self.opts.wait:
                self._end(REFUSED, f'refused: the commands on {topics.NEEDLE_COMMAND} did not '
                                   f'stop (or were not heard) within {self.opts.wait:g} s')
            return
        why = self._unsafe(now)
        if why:
            self._end(REFUSED, f'refused: {why}')
            return
        self._start = self._last_print = now
        self._limit = self._rule.time_limit(self._position(now))
        self._next(self._move, now)

    def _move(self, now):
        why = self._unsafe(now)
        if not why and now - self._foreign < 2 * PERIOD:
            why = f'another node commands on {topics.NEEDLE_COMMAND}'
        if not why and now - self._start > self._limit:
            why = f'not at the depth after {self._limit:.1f} s (blocked?)'
        position = self._joint[1]
        if why:
            self._stop(now, STOPPED, f'stopped at {position * MM:.1f} mm: {why}')
            return
        u1 = self._rule.command(position)
        if u1 == 0.0:
            self._stop(now, OK, None)
            return
        self._command(u1)
        self._moved = True
        if now - self._last_print >= 1.0:
            self._last_print = now
            _say(f'{position * MM:6.1f} mm (to {self._rule.target * MM:.1f} mm)')

    def _stop(self, now, code, text):
        self._command(0.0)
        self.exit_code, self._text = code, text
        self._next(self._settle, now)

    def _settle(self, now):
        """Zero commands for SETTLE s, then report where the needle stopped."""
        self._command(0.0)
        if now - self._since >= SETTLE:
            position = self._joint[1]
            self._end(self.exit_code, self._text or f'at {position * MM:.1f} mm (target '
                                                    f'{self._rule.target * MM:.1f} mm): done')

    def _end(self, code, text):
        self.exit_code, self.done = code, True
        print(f'retract: {text}', file=sys.stdout if code == OK else sys.stderr, flush=True)

    # ------------------------------------------------------------------ output

    def _command(self, u1):
        msg = NeedleCommand(u1=float(u1), u2=0.0)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = topics.TIP_FRAME
        self._own.append((msg.header.stamp.sec, msg.header.stamp.nanosec))
        self._pub.publish(msg)

    def finish(self, executor):
        """After the loop (done, or a signal): the needle stopped if this node moved it."""
        if self.done:
            return
        if self._moved:
            end = time.monotonic() + SETTLE
            while time.monotonic() < end:
                self._command(0.0)
                executor.spin_once(timeout_sec=PERIOD)
            where = f' at {self._joint[1] * MM:.1f} mm' if self._joint else ''
            self._end(STOPPED, f'interrupted: needle stopped{where}')
        else:
            self._end(STOPPED, 'interrupted before any motion')


def main(argv=None):
    full, own = split_ros_args(argv)
    opts = parse_args(own)
    sys.exit(run_tool(lambda: Retract(opts), full))
