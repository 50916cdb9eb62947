"""
ROS node of the CAN drive master.

A managed (lifecycle) node, after ros2_canopen and ros2/demos lifecycle_py.

Lifecycle (``~/change_state``, ``~/get_state``, ...):

- configure: declare and validate the parameters (a bad one: exit 2 naming it
  at start-up; a failed transition afterwards), open the bus named by
  ``bus.interface``/``bus.channel`` (socketcan on the rig, the python-can-remote
  server in simulation: the node knows no more) and the
  :class:`~robot_driver.drive_master.DriveMaster` (SYNC, heartbeat, guard cycle).
  No SDO: configure and every other callback return at once.
- activate: start the set-up of the drives (NMT, SDO set-up, CiA 402 to
  OPERATION_ENABLED) on the master's worker thread, beside the executor; the
  node is ACTIVE at once, and DriverStatus says ``motion_enabled`` only once
  the drives are enabled. Commands move the drives only while ACTIVE.
- deactivate: quick stop, zero targets (a running set-up is stopped).
- cleanup / shutdown (also on SIGINT/SIGTERM, through ``node_main``) / error:
  close the master (quick stop, disable voltage, release every drive's watch
  of the master heartbeat, disconnect).

With ``autostart`` (default) the node configures and activates itself at
start-up and retries every second until ACTIVE (the bus may come up later);
a set-up that failed only because the drives did not answer is started again
every second until it succeeds once (a drive in FAULT, a refused SDO or a
wrong identity wait for ``~/recover``), so a script can start it without a
lifecycle manager.

Topics:

- ``/needle/command`` (NeedleCommand, COMMAND QoS: after a stall only the newest
  is taken) in: passed to ``DriveMaster.command`` at
  once in the callback (a changed target goes on the bus there; the master
  sends it again on every cycle). The master clamps to the limits (reported:
  throttled log, diagnostics); a non-finite value, or a stamp older than
  ``command_timeout`` (or as far in the future) on the node clock, is refused
  and commands zero; before the node clock has a time (``use_sim_time``, no
  /clock yet) a command is ignored. The node never repeats a command: with none for
  ``command_timeout`` the master's own cycle zeroes both axes (watchdog, on
  the steady clock: it watches this process's input, and a paused ``/clock``
  must not keep the drives moving).
- ``/joint_states`` (JointState, joints ``insertion`` [m] and ``rotation``
  [rad]) out once the feedback TPDOs of every set-up drive for a SYNC are in
  (the SYNC rate), stamped with the feedback's bus time on the node clock
  (``needle_common.node_clock``); a drive that is not set up is left out.
- ``/robot/driver_status`` (DriverStatus) out at 10 Hz, on every lifecycle
  transition and at once on every event of the master (fault, set-up step or
  outcome, bus lost or back): ``motion_enabled`` only while commands move the
  drives, else ``reason`` names the cause by drive.
- ``/diagnostics`` out at 1 Hz and at once on every such event: one status per
  drive (ERROR on a fault, a lost heartbeat or bus, a failed set-up; WARN
  while a set-up runs, with its step) and one for the command path (WARN on
  clamping, refusals and watchdog stops since the last report, or when not
  ACTIVE).

Services (std_srvs/Trigger), each answered at once (accepted or refused; the
outcome shows on DriverStatus and /diagnostics): ``~/enable`` (set up and
enable the drives; ACTIVE only), ``~/halt`` (quick stop; until ``~/enable``
or ``~/recover``), ``~/recover`` (fault reset and enable; when INACTIVE it
leaves the drives disabled).

Executor: the EventsExecutor (``needle_common.node_main``: rclpy's
multi-threaded one delays callbacks by tens of ms here). No callback waits on
the bus; joint states and event-driven status come from threads of their own.
Python logging of the core (robot_driver.*) and of canopen and python-can
(e.g. canopen's decode errors on short frames) goes to the node's ROS log.
No exception leaves a callback: one is logged and the service refuses.
"""
import functools
import logging
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec
from needle_common.node_clock import on_node_clock
from needle_common.node_main import EVENTS, main_for
from needle_common.param_spec import ConfigError
from needle_common.qos import COMMAND, STREAM
from needle_common.ros_params import declare
from needle_steering_msgs.msg import DriverStatus, NeedleCommand
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from . import bus_config
from .cia402 import State
from .command_stats import CommandStats
from .drive_master import DriveMaster
from .joint_feed import JointFeed
from .parameters import NODE_SPEC, SPEC
from .remote_drive import FAULT_STATES

NODE_NAME = 'robot_driver'
SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR

AUTOSTART_RETRY = 1.0          # [s]
DIAGNOSTICS_PERIOD = 1.0       # [s]
STATUS_PERIOD = 0.1            # [s] of DriverStatus
LOG_THROTTLE = 1.0             # [s] between repeated warnings of one kind
EVENT_MIN_GAP = 0.02           # [s] between event-driven publications (a set-up step is one)
JOINTS = {'insertion': topics.INSERTION_JOINT, 'rotation': topics.ROTATION_JOINT}
FAULT_STATE_NAMES = {s.name for s in FAULT_STATES}
#: Loggers bridged into the ROS log: the core's, and the libraries' it runs on
BRIDGED_LOGGERS = {'robot_driver': logging.INFO, 'canopen': logging.WARNING,
                   'can': logging.WARNING}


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


def _transition(fn):
    """
    Wrap a lifecycle callback: log an unexpected exception and return ERROR.

    rclpy would hide the exception.
    """
    @functools.wraps(fn)
    def wrapper(self, state):
        try:
            return fn(self, state)
        # reported, then the error transition closes the master
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'{fn.__name__} failed: {type(exc).__name__}: {exc}')
            return ERROR
    return wrapper


def _service(fn):
    """Wrap a service callback so that it answers (refused) instead of raising."""
    @functools.wraps(fn)
    def wrapper(self, request, response):
        try:
            return fn(self, request, response)
        except Exception as exc:  # noqa: BLE001 - no exception may leave the node
            self.get_logger().error(f'{fn.__name__} failed: {type(exc).__name__}: {exc}')
            response.success, response.message = False, f'{type(exc).__name__}: {exc}'
            return response
    return wrapper


def _guarded(fn):
    """Wrap a timer or subscription callback so that it logs instead of raising."""
    @functools.wraps(fn)
    def wrapper(self, *args, **kwargs):
        try:
            return fn(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - no exception may leave the node
            self.get_logger().error(f'{fn.__name__} failed: {type(exc).__name__}: {exc}',
                                    throttle_duration_sec=LOG_THROTTLE)
    return wrapper


class DriverNode(LifecycleNode):
    """robot_driver: NeedleCommand -> CANopen CiA 402 drives -> JointState, as a managed node."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self._core_log = _RosLogHandler(self.get_logger())
        for name, level in BRIDGED_LOGGERS.items():
            lib = logging.getLogger(name)
            lib.addHandler(self._core_log)
            lib.setLevel(level)
            lib.propagate = False
        self._event = threading.Event()     # the master had news: publish status at once
        self._publish_lock = threading.Lock()
        # autostart: set up again while the drives do not answer
        self._setup_wanted = False
        self._setup_started = -math.inf
        self._node_params = declare(self, NODE_SPEC)
        # validated SPEC values, declared at the first configure
        self._values = None
        self._config_error = None
        self._constructing = True
        self.cfg = None
        self.master = None
        self._joints = None
        self._status_pub = None
        self._lifecycle = 'unconfigured'
        self._stats = CommandStats()
        self._fault_logged = ''

        self._joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, STREAM)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, STREAM)
        self._status_pub = self.create_publisher(DriverStatus, topics.DRIVER_STATUS, STREAM)
        self._publish_status()
        self.create_subscription(NeedleCommand, topics.NEEDLE_COMMAND, self._on_command, COMMAND)
        self.create_service(Trigger, '~/enable', self._on_enable)
        self.create_service(Trigger, '~/halt', self._on_halt)
        self.create_service(Trigger, '~/recover', self._on_recover)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self.create_timer(STATUS_PERIOD, self._on_status_timer)
        self._closing = False
        self._pusher = threading.Thread(target=self._push_events, name='driver_events',
                                        daemon=True)
        self._pusher.start()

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
        """Set the lifecycle state; each change is published at once on DriverStatus."""
        self._lifecycle_label = label
        if self._status_pub is not None:
            self._publish_status()

    def _autostart(self) -> None:
        """Configure and activate; called again every AUTOSTART_RETRY s until ACTIVE."""
        if self._lifecycle == 'unconfigured':
            self.trigger_configure()
        if self._lifecycle == 'inactive':
            faults = [f'{name}: {s.fault or s.state}'
                      for name, s in self.master.joint_state().drives.items()
                      if s.state in FAULT_STATE_NAMES]
            if faults:
                self.get_logger().error('autostart: not activating, drive in FAULT '
                                        f"({'; '.join(faults)}): call ~/recover",
                                        throttle_duration_sec=10.0)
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
        master = DriveMaster(cfg, listener=self._event.set)
        try:
            master.open()
        except Exception as exc:  # noqa: BLE001 - OSError, can.CanError, ... of whatever interface
            self.get_logger().error(f"cannot open the CAN bus (interface '{b.interface}', channel "
                                    f"'{b.channel}'): {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=10.0)
            try:
                master.close()
            except Exception:  # noqa: BLE001 - half open: nothing more to release
                pass
            return FAILURE
        self.cfg, self.master = cfg, master
        self._joints = JointFeed(master.drives, self._publish_joint_state, self._check_watchdog)
        self._lifecycle = 'inactive'
        self.get_logger().info(f"configured: bus '{b.interface}' '{b.channel}', SYNC every "
                               f'{b.sync_period * 1000:.0f} ms, drives ' +
                               ', '.join(f'{d.name} (node {d.node_id})' for d in cfg.drives))
        return SUCCESS

    @_transition
    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stats.zeroed()
        refused = self.master.start_setup()
        if refused:
            self.get_logger().error(f'activation refused: {refused}', throttle_duration_sec=10.0)
            return FAILURE
        self._setup_wanted = bool(self._node_params['autostart'])
        self._setup_started = time.monotonic()
        self._lifecycle = 'active'
        self.get_logger().info('active: drives being set up (outcome on robot/driver_status and '
                               'diagnostics); commands accepted once they are enabled')
        return SUCCESS

    @_transition
    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._lifecycle = 'inactive'
        self._setup_wanted = False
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
        self._closing = True
        self._event.set()
        if self.master is not None:     # not shut down through the lifecycle (e.g. mid-transition)
            try:
                self._close_master()
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f'closing the master failed: {exc}')
        for name in BRIDGED_LOGGERS:
            logging.getLogger(name).removeHandler(self._core_log)
        super().destroy_node()

    # --- commands -------------------------------------------------------------
    @_guarded
    def _on_command(self, msg: NeedleCommand) -> None:
        master = self.master
        log = self.get_logger()
        if master is None or self._lifecycle != 'active':
            self._stats.count('ignored_inactive')
            log.warning(f'command ignored: node {self._lifecycle}',
                        throttle_duration_sec=LOG_THROTTLE)
            return
        now = self.get_clock().now().nanoseconds
        if now == 0:                # use_sim_time before the first /clock: no age to judge
            self._stats.count('ignored_no_clock')
            log.warning('command ignored: no /clock time yet', throttle_duration_sec=LOG_THROTTLE)
            return
        u1, u2 = msg.u1, msg.u2
        self._stats.count('received')
        if not (math.isfinite(u1) and math.isfinite(u2)):
            self._stats.count('refused_non_finite')
            log.error(f'non-finite command ({u1}, {u2}) refused: zero velocity',
                      throttle_duration_sec=LOG_THROTTLE)
            u1 = u2 = 0.0
        else:
            age = now * 1e-9 - stamp_to_sec(msg.header.stamp)
            if abs(age) > self.cfg.command_timeout:
                self._stats.count('refused_stale')
                log.warning(f'command stamped {age:.3f} s ago refused (limit '
                            f'{self.cfg.command_timeout} s): zero velocity',
                            throttle_duration_sec=LOG_THROTTLE)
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
                        f'({clamped[0]:.6g}, {clamped[1]:.6g})',
                        throttle_duration_sec=LOG_THROTTLE)
        if any(result.soft_limited):
            self._stats.count('soft_limited')
            log.warning('insertion slowed or stopped at its travel limit',
                        throttle_duration_sec=LOG_THROTTLE)
        if not result.enabled and (u1 or u2):
            log.warning('command not executed: drives halted or faulted (~/enable or ~/recover)',
                        throttle_duration_sec=LOG_THROTTLE)

    def _check_watchdog(self) -> None:
        if self.cfg is not None and self._stats.check_watchdog(time.monotonic(),
                                                               self.cfg.command_timeout):
            self.get_logger().warning(f'no command for {self.cfg.command_timeout:.3f} s: both '
                                      'axes stopped (watchdog)',
                                      throttle_duration_sec=LOG_THROTTLE)

    # --- services --------------------------------------------------------------
    @_service
    def _on_enable(self, request, response):
        if self._lifecycle != 'active' or self.master is None:
            response.success, response.message = (
                False, f'node {self._lifecycle}: activate it first')
            return response
        self._stats.zeroed()
        refused = self.master.start_setup()
        response.success = refused is None
        response.message = f'enable refused: {refused}' if refused else \
            'enable accepted: set-up running; outcome on robot/driver_status and diagnostics'
        return response

    @_service
    def _on_halt(self, request, response):
        if self.master is None:
            response.success, response.message = (
                False, f'node {self._lifecycle}: no bus to halt on')
            return response
        self.master.halt()
        self._setup_wanted = False
        self._stats.zeroed()
        response.success = True
        response.message = 'quick stop: drives halted; ~/enable or ~/recover to move again'
        return response

    @_service
    def _on_recover(self, request, response):
        master = self.master
        if master is None:
            response.success, response.message = (
                False, f'node {self._lifecycle}: configure it first')
            return response
        if master.joint_state().setup_running:
            response.success = False
            response.message = 'recover refused: a set-up is running (~/halt stops it)'
            return response
        self._stats.zeroed()
        active = self._lifecycle == 'active'
        master.halt()
        refused = master.start_setup(fault_reset=True, target=State.OPERATION_ENABLED if active
                                     else State.SWITCH_ON_DISABLED)
        response.success = refused is None
        if refused:
            response.message = f'recover refused: {refused}'
        else:
            self._fault_logged = ''
            response.message = ('recover accepted: set-up and fault reset running, then ' +
                                ('OPERATION_ENABLED' if active else
                                 f'disabled while the node is {self._lifecycle}') +
                                '; outcome on robot/driver_status and diagnostics')
        return response

    # --- publishing ------------------------------------------------------------
    @_guarded
    def _on_status_timer(self) -> None:
        self._publish_status()
        master = self.master
        if not self._setup_wanted or master is None or self._lifecycle != 'active':
            return
        js = master.joint_state()
        if js.enabled:
            self._setup_wanted = False      # set up once: from here on only ~/enable, ~/recover
        elif not js.setup_running and js.setup_error:
            if not js.setup_no_answer:
                self._setup_wanted = False  # a fault, a refusal, an identity: ~/recover
            elif time.monotonic() - self._setup_started >= AUTOSTART_RETRY:
                self._setup_started = time.monotonic()
                self.get_logger().warning(f'autostart: set-up again ({js.setup_error})',
                                          throttle_duration_sec=10.0)
                master.start_setup()

    def _push_events(self) -> None:
        """Thread: DriverStatus and /diagnostics at once when the master had news."""
        while True:
            self._event.wait()
            if self._closing:
                return
            self._event.clear()
            try:
                self._publish_status()
                self._publish_diagnostics(event=True)
            except Exception as exc:  # noqa: BLE001 - a publisher destroyed at shutdown
                if self._closing:
                    return
                self.get_logger().error(f'event publication failed: {type(exc).__name__}: {exc}',
                                        throttle_duration_sec=LOG_THROTTLE)
            time.sleep(EVENT_MIN_GAP)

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
            msg.reason = self._not_moving(js)
        with self._publish_lock:
            self._status_pub.publish(msg)

    @staticmethod
    def _not_moving(js) -> str:
        """Why the drives do not move on command, by drive."""
        if js.bus_error:
            return f'CAN bus lost ({js.bus_error}); ~/recover once it is back'
        if js.setup_running:
            return 'set-up running: ' + '; '.join(f'{n}: {s.setup}' for n, s in js.drives.items())
        states = [f'{name}: {s.fault or s.state}' for name, s in js.drives.items()
                  if s.fault or s.state != 'OPERATION_ENABLED']
        if js.setup_error and not states:
            states = [f'set-up failed: {js.setup_error}']
        elif js.setup_error:
            states.append(f'set-up failed: {js.setup_error}')
        return ('; '.join(states) if states else 'halted') + ' (~/enable or ~/recover)'

    def _publish_joint_state(self, stamp: float, names, position, velocity) -> None:
        stamp = on_node_clock(self.get_clock(), stamp)      # the bus time is wall-clock time
        if stamp is None or math.isnan(stamp):
            return
        msg = JointState()
        msg.header.stamp = sec_to_stamp(stamp)
        msg.name = [JOINTS[name] for name in names]
        msg.position = [float(p) for p in position]
        msg.velocity = [float(v) for v in velocity]
        self._joint_pub.publish(msg)

    @_guarded
    def _publish_diagnostics(self, event: bool = False) -> None:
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
                arr.status.append(DiagnosticStatus(level=DiagnosticStatus.STALE,
                                                   name=f'robot_driver: {name} drive',
                                                   message=f'node {self._lifecycle}: no bus'))
        arr.status.append(self._command_status(master, js, count=not event))
        with self._publish_lock:
            self._diag_pub.publish(arr)

    def _drive_status(self, d, s, js) -> DiagnosticStatus:
        status = DiagnosticStatus(name=f'robot_driver: {d.name} drive',
                                  hardware_id=f'CANopen node {d.node_id}')
        # a lost heartbeat the master judged is a fault
        if s.fault or s.state in FAULT_STATE_NAMES:
            status.level, status.message = DiagnosticStatus.ERROR, s.fault or s.state
        elif s.setup.startswith('set-up failed'):
            status.level, status.message = DiagnosticStatus.ERROR, s.setup
        elif js.setup_running:
            status.level, status.message = DiagnosticStatus.WARN, f'{s.state}, {s.setup}'
        elif js.setup_error and self._lifecycle == 'active':
            status.level, status.message = DiagnosticStatus.WARN, \
                f'{s.state}: not enabled, set-up failed: {js.setup_error}'
        # not yet judged (or a stall of this process)
        elif not s.heartbeat_ok:
            status.level, status.message = DiagnosticStatus.WARN, f'{s.state}, no recent heartbeat'
        elif self._lifecycle == 'active' and s.state != 'OPERATION_ENABLED':
            status.level, status.message = DiagnosticStatus.WARN, s.state
        else:
            status.level, status.message = DiagnosticStatus.OK, s.state
        i = self.cfg.drives.index(d)
        values = {'state': s.state, 'nmt': s.nmt, 'heartbeat_ok': s.heartbeat_ok, 'fault': s.fault,
                  'emcy': ' '.join(f'0x{code:04X}' for code in s.emcy),
                  'mode': '' if s.mode is None else s.mode, 'setup': s.setup,
                  'position': f'{js.position[i]:.9g}', 'velocity': f'{js.velocity[i]:.9g}'}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return status

    def _command_status(self, master, js, count: bool = True) -> DiagnosticStatus:
        """
        Report the command path; ``count``: a periodic report.

        A periodic report takes the counts since the last.
        """
        status = DiagnosticStatus(name='robot_driver: command path', hardware_id='robot_driver')
        recent = self._stats.since_report() if count else dict.fromkeys(self._stats.FIELDS, 0)
        total = self._stats.total
        age = time.monotonic() - self._stats.last_command
        lateness = master.cycle_lateness() if master is not None and count else math.nan
        problems = [f'{recent[k]} {k.replace("_", " ")}'
                    for k in ('clamped', 'refused_non_finite', 'refused_stale', 'watchdog_stops',
                              'soft_limited')
                    if recent[k]]
        if js is not None and js.bus_error:
            status.level, status.message = DiagnosticStatus.ERROR, f'CAN bus lost ({js.bus_error})'
        elif self._lifecycle != 'active':
            status.level, status.message = (DiagnosticStatus.WARN,
                                            f'node {self._lifecycle}: commands ignored')
        elif problems:
            status.level, status.message = (DiagnosticStatus.WARN,
                                            'since last report: ' + ', '.join(problems))
        elif js is not None and not js.enabled:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'motion disabled: {self._not_moving(js)}'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'commands passed on'
        values = {'lifecycle': self._lifecycle,
                  'motion_enabled': bool(js is not None and js.enabled),
                  'bus': (f'lost: {js.bus_error}' if js.bus_error else 'ok') if js else 'closed',
                  **{f'{k}_total': v for k, v in total.items()},
                  'last_command_age': f'{age:.3f}' if math.isfinite(age) else 'inf',
                  'command_timeout': self.cfg.command_timeout if self.cfg else '',
                  'cycle_lateness_max': f'{lateness:.4f}'}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return status


main = main_for(DriverNode, NODE_NAME, NODE_SPEC + SPEC, executor=EVENTS)
