"""ROS node of the CAN drive master: a managed (lifecycle) node, after ros2_canopen and ros2/demos lifecycle_py.

Lifecycle (``~/change_state``, ``~/get_state``, ...):

- configure: declare and validate the parameters (a bad one: exit 2 naming it
  at start-up; a failed transition afterwards), open the bus named by
  ``bus.interface``/``bus.channel`` (socketcan on the rig, the python-can-remote
  server in simulation: the node knows no more) and the
  :class:`~robot_driver.drive_master.DriveMaster` (SYNC, heartbeat, guard cycle).
- activate: enable the drives (NMT, SDO set-up, CiA 402 to OPERATION_ENABLED).
  Commands move the drives only while ACTIVE.
- deactivate: quick stop, zero targets.
- cleanup / shutdown (also on SIGINT/SIGTERM, through ``node_main``) / error:
  close the master (quick stop, disable voltage, release the drives' watch of
  the master heartbeat, disconnect).

With ``autostart`` (default) the node configures and activates itself at
start-up and retries every second until ACTIVE (the bus or the drives may come
up later; a drive in FAULT waits for ``~/recover``), so a script can start it
without a lifecycle manager.

Topics:

- ``/needle/command`` (NeedleCommand) in: passed to ``DriveMaster.command`` at
  once in the callback (the asynchronous RPDO goes on the bus there). The
  master clamps to the limits (reported: throttled log, diagnostics); a non-finite
  value, or a stamp older than ``command_timeout`` (or as far in the future),
  is refused and commands zero. The node never repeats a command: with none
  for ``command_timeout`` the master's own cycle zeroes both axes (watchdog).
- ``/robot/joint_states`` (JointState, joints ``insertion`` [m] and ``rotation``
  [rad]) out once the feedback TPDOs of every drive for a SYNC are in (the SYNC
  rate), stamped with the feedback's bus time; published whenever configured.
- ``/diagnostics`` out at 1 Hz: one status per drive (ERROR on a fault or a lost
  heartbeat) and one for the command path (WARN on clamping, refusals and
  watchdog stops since the last report, or when not ACTIVE).

Services (std_srvs/Trigger): ``~/enable`` (enable the drives; ACTIVE only),
``~/halt`` (quick stop; until ``~/enable`` or ``~/recover``), ``~/recover``
(fault reset and enable; when INACTIVE it leaves the drives disabled).

Executor: the EventsExecutor (``needle_common.node_main``: rclpy's
multi-threaded one delays callbacks by tens of ms here). Only the lifecycle
transitions, ``~/enable`` and ``~/recover`` block it (SDO set-up, at most a few
seconds, no motion meanwhile); joint states come from a thread of their own.
"""
import collections
import functools
import logging
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from needle_steering_msgs.msg import DriverStatus, NeedleCommand
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec
from needle_common.node_main import EVENTS, main_for
from needle_common.param_spec import ConfigError
from needle_common.qos import STREAM
from needle_common.ros_params import declare

from . import bus_config
from .drive_master import DriveMaster
from .parameters import NODE_SPEC, SPEC
from .remote_drive import FAULT_STATES, SYNC_TPDOS, DriveError

NODE_NAME = 'robot_driver'
SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR

AUTOSTART_RETRY = 1.0          # [s]
DIAGNOSTICS_PERIOD = 1.0       # [s]
STATUS_PERIOD = 0.1            # [s] of DriverStatus
LOG_THROTTLE = 1.0             # [s] between repeated warnings of one kind
JOINTS = {'insertion': topics.INSERTION_JOINT, 'rotation': topics.ROTATION_JOINT}
FAULT_STATE_NAMES = {s.name for s in FAULT_STATES}


class _RosLogHandler(logging.Handler):
    """Python logging of the core (robot_driver.*) into the node's ROS logger."""

    def __init__(self, ros_logger):
        super().__init__(logging.INFO)
        self._log = ros_logger

    def emit(self, record):
        try:
            msg = self.format(record)
            if record.levelno >= logging.ERROR:
                self._log.error(msg)
            elif record.levelno >= logging.WARNING:
                self._log.warning(msg)
            else:
                self._log.info(msg)
        except Exception:       # never let logging break the master's threads
            self.handleError(record)


class _CommandStats:
    """Counters of the command path; the totals go to diagnostics, the per-report ones set its level."""

    FIELDS = ('received', 'clamped', 'soft_limited', 'refused_non_finite', 'refused_stale',
              'ignored_inactive', 'watchdog_stops')

    def __init__(self):
        self._lock = threading.Lock()
        self.total = dict.fromkeys(self.FIELDS, 0)
        self._reported = dict(self.total)
        self.last_command = -math.inf       # monotonic time of the last command passed to the master
        self._moving = False                # the last command asked for motion
        self._watchdog_counted = True

    def count(self, field: str) -> None:
        with self._lock:
            self.total[field] += 1

    def zeroed(self) -> None:
        """The master's request was zeroed (halt, deactivate, enable, recover): no watchdog stop follows."""
        with self._lock:
            self._moving = False

    def commanded(self, now: float, moving: bool) -> None:
        with self._lock:
            self.last_command = now
            self._moving = moving
            self._watchdog_counted = not moving

    def check_watchdog(self, now: float, timeout: float) -> bool:
        """True once per watchdog stop: the last command asked for motion and is ``timeout`` old."""
        with self._lock:
            if self._moving and not self._watchdog_counted and now - self.last_command >= timeout:
                self._watchdog_counted = True
                self.total['watchdog_stops'] += 1
                return True
        return False

    def since_report(self) -> dict:
        """Counts since the previous call."""
        with self._lock:
            out = {k: self.total[k] - self._reported[k] for k in self.FIELDS}
            self._reported = dict(self.total)
        return out


class _JointStatePublisher:
    """Publishes the joint state once the feedback TPDOs of every drive for a SYNC are in.

    canopen's receive thread counts each drive's synchronous TPDOs; when every one has come
    once more (the drives' answers to one SYNC, even when they interleave with
    the next SYNC's) it takes a snapshot (stamp, positions, velocities) into a
    queue, so that feedback a stall of this process let pile up still comes out
    one message per SYNC. A thread of its own publishes the snapshots and calls
    ``idle()`` at least every 50 ms.
    """

    def __init__(self, master: DriveMaster, publish, idle):
        self._drives = tuple(master.drives)
        self._publish = publish
        self._idle = idle
        self._received = {(d.name, n): 0 for d in self._drives for n in SYNC_TPDOS}
        self._complete = 0                  # SYNCs whose feedback every TPDO has delivered
        self._queue = collections.deque(maxlen=100)
        self._ready = threading.Event()
        self._stop = False
        for d in self._drives:
            for n in SYNC_TPDOS:
                d.node.tpdo[n].add_callback(functools.partial(self._on_tpdo, (d.name, n)))
        self._thread = threading.Thread(target=self._run, name='joint_state_publisher', daemon=True)
        self._thread.start()

    def _on_tpdo(self, key, _pdo_map) -> None:
        self._received[key] += 1            # canopen's one receive thread: no lock needed
        if min(self._received.values()) > self._complete:
            self._complete += 1
            self._queue.append((max(d.stamp for d in self._drives), tuple(d.position for d in self._drives),
                                tuple(d.velocity for d in self._drives)))
            self._ready.set()

    def _run(self) -> None:
        while not self._stop:
            if self._ready.wait(0.05):
                self._ready.clear()
                while self._queue and not self._stop:
                    self._publish(*self._queue.popleft())
            self._idle()

    def stop(self) -> None:
        self._stop = True
        self._ready.set()
        if self._thread is not threading.current_thread():
            self._thread.join(1.0)


def _transition(fn):
    """A lifecycle callback that logs an unexpected exception and returns ERROR (rclpy would hide it)."""
    @functools.wraps(fn)
    def wrapper(self, state):
        try:
            return fn(self, state)
        except Exception as exc:  # noqa: BLE001 - reported, then the error transition closes the master
            self.get_logger().error(f'{fn.__name__} failed: {type(exc).__name__}: {exc}')
            return ERROR
    return wrapper


class DriverNode(LifecycleNode):
    """robot_driver: NeedleCommand -> CANopen CiA 402 drives -> JointState, as a managed node."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self._core_log = _RosLogHandler(self.get_logger())
        core = logging.getLogger('robot_driver')
        core.addHandler(self._core_log)
        core.setLevel(logging.INFO)
        core.propagate = False
        self._node_params = declare(self, NODE_SPEC)
        self._values = None                 # validated SPEC values, declared at the first configure
        self._config_error = None
        self._constructing = True
        self.cfg = None
        self.master = None
        self._joints = None
        self._status_pub = None
        self._lifecycle = 'unconfigured'
        self._stats = _CommandStats()
        self._fault_logged = ''

        self._joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, STREAM)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, STREAM)
        self._status_pub = self.create_publisher(DriverStatus, topics.DRIVER_STATUS, STREAM)
        self._publish_status()
        self.create_subscription(NeedleCommand, topics.NEEDLE_COMMAND, self._on_command, STREAM)
        self.create_service(Trigger, '~/enable', self._on_enable)
        self.create_service(Trigger, '~/halt', self._on_halt)
        self.create_service(Trigger, '~/recover', self._on_recover)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self.create_timer(STATUS_PERIOD, self._publish_status)

        self._autostart_timer = None
        if self._node_params['autostart']:
            self._autostart()
            if self._config_error is not None:
                raise self._config_error            # node_main: exit 2 with the parameter named
            if self._lifecycle != 'active':
                self._autostart_timer = self.create_timer(AUTOSTART_RETRY, self._autostart)
        self._constructing = False

    # --- lifecycle ----------------------------------------------------------
    @property
    def _lifecycle(self) -> str:
        return self._lifecycle_label

    @_lifecycle.setter
    def _lifecycle(self, label: str) -> None:
        """The lifecycle state; each change is published at once on DriverStatus."""
        self._lifecycle_label = label
        if self._status_pub is not None:
            self._publish_status()

    def _autostart(self) -> None:
        """Configure and activate; called again every AUTOSTART_RETRY s until ACTIVE."""
        if self._lifecycle == 'unconfigured':
            self.trigger_configure()
        if self._lifecycle == 'inactive':
            faults = [f'{name}: {s.fault or s.state}' for name, s in self.master.joint_state().drives.items()
                      if s.state in FAULT_STATE_NAMES]
            if faults:
                self.get_logger().error(f"autostart: not activating, drive in FAULT ({'; '.join(faults)}): "
                                        'call ~/recover', throttle_duration_sec=10.0)
            else:
                self.trigger_activate()
        if self._lifecycle in ('active', 'finalized') and self._autostart_timer is not None:
            self._autostart_timer.cancel()
            self._autostart_timer = None

    def _load_config(self) -> bus_config.DriverConfig:
        if self._config_error is not None:
            raise self._config_error
        try:
            if self._values is None:
                self._values = declare(self, SPEC)
            return bus_config.load(self._values)
        except ConfigError as exc:
            self._config_error = exc        # parameters are read-only: it stays wrong
            raise

    @_transition
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            cfg = self._load_config()
        except ConfigError as exc:
            if not self._constructing:
                self.get_logger().error(f'configuration error: {exc}')
            return FAILURE
        b = cfg.bus
        master = DriveMaster(cfg)
        try:
            master.open()
        except Exception as exc:  # noqa: BLE001 - OSError, can.CanError, ... of whatever interface
            self.get_logger().error(f"cannot open the CAN bus (interface '{b.interface}', channel "
                                    f"'{b.channel}'): {type(exc).__name__}: {exc}", throttle_duration_sec=10.0)
            try:
                master.close()
            except Exception:  # noqa: BLE001 - half open: nothing more to release
                pass
            return FAILURE
        self.cfg, self.master = cfg, master
        self._joints = _JointStatePublisher(master, self._publish_joint_state, self._check_watchdog)
        self._lifecycle = 'inactive'
        self.get_logger().info(f"configured: bus '{b.interface}' '{b.channel}', SYNC every "
                               f'{b.sync_period * 1000:.0f} ms, drives ' +
                               ', '.join(f'{d.name} (node {d.node_id})' for d in cfg.drives))
        return SUCCESS

    @_transition
    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._stats.zeroed()
            self.master.enable()
        except DriveError as exc:
            self.master.halt()
            self.get_logger().error(f'activation failed: {exc}', throttle_duration_sec=10.0)
            return FAILURE
        self._lifecycle = 'active'
        self.get_logger().info('active: drives OPERATION_ENABLED, commands accepted')
        return SUCCESS

    @_transition
    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._lifecycle = 'inactive'
        self.master.halt()
        self._stats.zeroed()
        self.get_logger().info('inactive: drives quick-stopped, commands ignored')
        return SUCCESS

    @_transition
    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._close_master()
        self._lifecycle = 'unconfigured'
        return SUCCESS

    @_transition
    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._close_master()
        self._lifecycle = 'finalized'
        if self._autostart_timer is not None:
            self._autostart_timer.cancel()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f'error in transition from {state.label}: closing the master')
        try:
            self._close_master()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'closing the master failed: {exc}')
        self._lifecycle = 'unconfigured'
        return SUCCESS

    def _close_master(self) -> None:
        """Quick stop, disable and release the drives, disconnect (DriveMaster.close)."""
        master, self.master = self.master, None
        if self._joints is not None:
            self._joints.stop()
            self._joints = None
        if master is not None:
            master.close()
            self._stats.zeroed()
            self.get_logger().info('master closed: drives stopped and disabled')

    def destroy_node(self):
        if self.master is not None:     # not shut down through the lifecycle (e.g. mid-transition)
            try:
                self._close_master()
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f'closing the master failed: {exc}')
        logging.getLogger('robot_driver').removeHandler(self._core_log)
        super().destroy_node()

    # --- commands -------------------------------------------------------------
    def _on_command(self, msg: NeedleCommand) -> None:
        master = self.master
        log = self.get_logger()
        if master is None or self._lifecycle != 'active':
            self._stats.count('ignored_inactive')
            log.warning(f'command ignored: node {self._lifecycle}', throttle_duration_sec=LOG_THROTTLE)
            return
        u1, u2 = msg.u1, msg.u2
        self._stats.count('received')
        if not (math.isfinite(u1) and math.isfinite(u2)):
            self._stats.count('refused_non_finite')
            log.error(f'non-finite command ({u1}, {u2}) refused: zero velocity', throttle_duration_sec=LOG_THROTTLE)
            u1 = u2 = 0.0
        else:
            age = time.time() - stamp_to_sec(msg.header.stamp)
            if abs(age) > self.cfg.command_timeout:
                self._stats.count('refused_stale')
                log.warning(f'command stamped {age:.3f} s ago refused (limit {self.cfg.command_timeout} s): '
                            'zero velocity', throttle_duration_sec=LOG_THROTTLE)
                u1 = u2 = 0.0
        try:
            result = master.command(u1, u2)
        except Exception as exc:  # noqa: BLE001 - closing under us: nothing to move
            log.warning(f'command not passed on: {exc}', throttle_duration_sec=LOG_THROTTLE)
            return
        self._stats.commanded(time.monotonic(), u1 != 0.0 or u2 != 0.0)
        if any(result.velocity_clamped):
            self._stats.count('clamped')
            limits = [d.limits.max_velocity for d in self.cfg.drives]
            clamped = [math.copysign(min(abs(u), m), u) for u, m in zip((u1, u2), limits)]
            log.warning(f'command ({u1:.6g} m/s, {u2:.6g} rad/s) exceeds the speed limits '
                        f'({limits[0]:.6g} m/s, {limits[1]:.6g} rad/s): clamped to '
                        f'({clamped[0]:.6g}, {clamped[1]:.6g})', throttle_duration_sec=LOG_THROTTLE)
        if any(result.soft_limited):
            self._stats.count('soft_limited')
            log.warning('insertion slowed or stopped at its travel limit', throttle_duration_sec=LOG_THROTTLE)
        if not result.enabled and (u1 or u2):
            log.warning('command not executed: drives halted or faulted (~/enable or ~/recover)',
                        throttle_duration_sec=LOG_THROTTLE)

    def _check_watchdog(self) -> None:
        if self.cfg is not None and self._stats.check_watchdog(time.monotonic(), self.cfg.command_timeout):
            self.get_logger().warning(f'no command for {self.cfg.command_timeout:.3f} s: both axes stopped '
                                      '(watchdog)', throttle_duration_sec=LOG_THROTTLE)

    # --- services --------------------------------------------------------------
    def _on_enable(self, request, response):
        if self._lifecycle != 'active' or self.master is None:
            response.success, response.message = False, f'node {self._lifecycle}: activate it first'
            return response
        try:
            self._stats.zeroed()
            self.master.enable()
            response.success, response.message = True, 'drives OPERATION_ENABLED'
        except DriveError as exc:
            response.success, response.message = False, f'enable failed: {exc}'
        return response

    def _on_halt(self, request, response):
        if self.master is None:
            response.success, response.message = False, f'node {self._lifecycle}: no bus to halt on'
            return response
        self.master.halt()
        self._stats.zeroed()
        response.success = True
        response.message = 'quick stop: drives halted; ~/enable or ~/recover to move again'
        return response

    def _on_recover(self, request, response):
        master = self.master
        if master is None:
            response.success, response.message = False, f'node {self._lifecycle}: configure it first'
            return response
        try:
            self._stats.zeroed()
            master.recover()
            if self._lifecycle == 'active':
                response.message = 'faults reset: drives OPERATION_ENABLED'
            else:
                master.disable()
                response.message = f'faults reset: drives disabled while the node is {self._lifecycle}'
            response.success = True
            self._fault_logged = ''
        except DriveError as exc:
            response.success, response.message = False, f'recover failed: {exc}'
        return response

    # --- publishing ------------------------------------------------------------
    def _publish_status(self) -> None:
        """DriverStatus: whether commands move the drives now, and why not."""
        if self._status_pub is None:
            return
        msg = DriverStatus(lifecycle=self._lifecycle)
        msg.header.stamp = self.get_clock().now().to_msg()
        master = self.master
        js = master.joint_state() if master is not None else None
        if self._lifecycle != 'active' or js is None:
            msg.reason = f'node {self._lifecycle}'
        elif js.enabled:
            msg.motion_enabled = True
        else:
            states = [f'{name}: {s.fault or s.state}' for name, s in js.drives.items()
                      if s.fault or s.state != 'OPERATION_ENABLED']
            msg.reason = ('; '.join(states) if states else 'halted') + ' (~/enable or ~/recover)'
        self._status_pub.publish(msg)

    def _publish_joint_state(self, stamp: float, position, velocity) -> None:
        if math.isnan(stamp):
            return
        msg = JointState()
        msg.header.stamp = sec_to_stamp(stamp)
        msg.name = [JOINTS[d.name] for d in self.cfg.drives]
        msg.position = [float(p) for p in position]
        msg.velocity = [float(v) for v in velocity]
        self._joint_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        master, cfg = self.master, self.cfg
        js = master.joint_state() if master is not None else None
        if js is not None:
            if js.fault and js.fault != self._fault_logged:
                self.get_logger().error(f'drive fault: {js.fault} (~/recover to reset)')
            self._fault_logged = js.fault
            for d in cfg.drives:
                arr.status.append(self._drive_status(d, js.drives[d.name], js))
        else:
            for name in JOINTS:
                arr.status.append(DiagnosticStatus(level=DiagnosticStatus.STALE, name=f'robot_driver: {name} drive',
                                                   message=f'node {self._lifecycle}: no bus'))
        arr.status.append(self._command_status(master, js))
        self._diag_pub.publish(arr)

    def _drive_status(self, d, s, js) -> DiagnosticStatus:
        status = DiagnosticStatus(name=f'robot_driver: {d.name} drive', hardware_id=f'CANopen node {d.node_id}')
        if s.fault or s.state in FAULT_STATE_NAMES:       # a lost heartbeat the master judged is a fault
            status.level, status.message = DiagnosticStatus.ERROR, s.fault or s.state
        elif not s.heartbeat_ok:                            # not yet judged (or a stall of this process)
            status.level, status.message = DiagnosticStatus.WARN, f'{s.state}, no recent heartbeat'
        elif self._lifecycle == 'active' and s.state != 'OPERATION_ENABLED':
            status.level, status.message = DiagnosticStatus.WARN, s.state
        else:
            status.level, status.message = DiagnosticStatus.OK, s.state
        i = self.cfg.drives.index(d)
        values = {'state': s.state, 'nmt': s.nmt, 'heartbeat_ok': s.heartbeat_ok, 'fault': s.fault,
                  'emcy': ' '.join(f'0x{code:04X}' for code in s.emcy),
                  'position': f'{js.position[i]:.9g}', 'velocity': f'{js.velocity[i]:.9g}'}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return status

    def _command_status(self, master, js) -> DiagnosticStatus:
        status = DiagnosticStatus(name='robot_driver: command path', hardware_id='robot_driver')
        recent = self._stats.since_report()
        total = self._stats.total
        age = time.monotonic() - self._stats.last_command
        lateness = master.cycle_lateness() if master is not None else math.nan
        problems = [f'{recent[k]} {k.replace("_", " ")}' for k in
                    ('clamped', 'refused_non_finite', 'refused_stale', 'watchdog_stops', 'soft_limited') if recent[k]]
        if self._lifecycle != 'active':
            status.level, status.message = DiagnosticStatus.WARN, f'node {self._lifecycle}: commands ignored'
        elif problems:
            status.level, status.message = DiagnosticStatus.WARN, 'since last report: ' + ', '.join(problems)
        elif js is not None and not js.enabled:
            status.level, status.message = DiagnosticStatus.WARN, 'motion disabled (halted or fault)'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'commands passed on'
        values = {'lifecycle': self._lifecycle, 'motion_enabled': bool(js is not None and js.enabled),
                  **{f'{k}_total': v for k, v in total.items()},
                  'last_command_age': f'{age:.3f}' if math.isfinite(age) else 'inf',
                  'command_timeout': self.cfg.command_timeout if self.cfg else '',
                  'cycle_lateness_max': f'{lateness:.4f}'}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return status


main = main_for(DriverNode, NODE_NAME, NODE_SPEC + SPEC, executor=EVENTS)
