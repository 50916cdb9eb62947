"""
The one place a python-can bus is opened: socketcan on a rig, remote or virtual in simulation.

python-can-remote's ``RemoteBus`` hands periodic messages to the server
(``CyclicSendTask``), which has two faults for CANopen: its ``modify_data``
calls ``super(self)`` and raises TypeError, so canopen cannot update a
heartbeat or cyclic PDO; and the server keeps sending for a while after its
client died, so a killed process would go on producing heartbeats. The bus
opened here for ``remote`` sends periodic messages from a thread of this
process instead (python-can's default ``ThreadBasedCyclicSendTask``).
"""
import functools

import can

#: Longest a canopen.Network's receive thread blocks (s), set before connect():
#: bounds how long closing a network takes (canopen's default is 1 s).
NOTIFIER_CYCLE = 0.1


def open_bus(interface: str, channel: str, bitrate: int) -> can.BusABC:
    """Open the bus named by the configuration."""
    if interface == 'remote':
        return _local_cyclic_remote_bus()(channel=channel, bitrate=bitrate)
    return can.Bus(interface=interface, channel=channel, bitrate=bitrate)


@functools.cache
def _local_cyclic_remote_bus() -> type:
    """
    Return a RemoteBus whose periodic messages this process sends.

    python-can-remote is imported only if used.
    """
    from can_remote.client import RemoteBus

    class LocalCyclicRemoteBus(RemoteBus):
        _send_periodic_internal = can.BusABC._send_periodic_internal
    return LocalCyclicRemoteBus
