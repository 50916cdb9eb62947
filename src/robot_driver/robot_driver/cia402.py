"""
CiA 402 drive state machine as pure logic, shared by the master and the simulated drive.

The drive side applies :func:`transition` to each received controlword
(0x6040) and reports :func:`statusword` (0x6041); the master decodes the
statusword with :func:`state_of` and asks :func:`next_controlword` for the
next step towards the state it wants. Both sides use the one table
:data:`TRANSITIONS` (CiA 402 transitions 2-12, 15, 16).
"""
from collections import deque
from enum import Enum
from pathlib import Path
from typing import Optional

#: Object dictionary of a generic CiA 402 drive (standard CiA 301/402 objects only).
EDS_FILE = str(Path(__file__).parent / 'data' / 'cia402_drive.eds')

# Object dictionary indices used by master and drive.
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
MODES_OF_OPERATION = 0x6060
MODES_OF_OPERATION_DISPLAY = 0x6061
ERROR_CODE = 0x603F
POSITION_ACTUAL = 0x6064
FOLLOWING_ERROR_WINDOW = 0x6065
FOLLOWING_ERROR_TIMEOUT = 0x6066
VELOCITY_ACTUAL = 0x606C
PROFILE_ACCELERATION = 0x6083
PROFILE_DECELERATION = 0x6084
QUICK_STOP_DECELERATION = 0x6085
TARGET_VELOCITY = 0x60FF
PROFILE_VELOCITY_MODE = 3

FAULT_RESET_BIT = 0x80
STATUS_REMOTE = 0x0200


class State(Enum):
    """Drive states with their statusword (mask, value) pattern."""

    NOT_READY = (0x4F, 0x00)
    SWITCH_ON_DISABLED = (0x4F, 0x40)
    READY_TO_SWITCH_ON = (0x6F, 0x21)
    SWITCHED_ON = (0x6F, 0x23)
    OPERATION_ENABLED = (0x6F, 0x27)
    QUICK_STOP_ACTIVE = (0x6F, 0x07)
    FAULT_REACTION_ACTIVE = (0x4F, 0x0F)
    FAULT = (0x4F, 0x08)


class Command(Enum):
    """Controlword commands with their (mask, value) pattern and the value sent."""

    SHUTDOWN = (0x87, 0x06)
    SWITCH_ON = (0x8F, 0x07)          # also 'disable operation' from OPERATION_ENABLED
    ENABLE_OPERATION = (0x8F, 0x0F)
    DISABLE_VOLTAGE = (0x82, 0x00)
    QUICK_STOP = (0x86, 0x02)

    @property
    def controlword(self) -> int:
        return self.value[1]


S, C = State, Command
TRANSITIONS = {
    (S.SWITCH_ON_DISABLED, C.SHUTDOWN): S.READY_TO_SWITCH_ON,          # 2
    (S.READY_TO_SWITCH_ON, C.SWITCH_ON): S.SWITCHED_ON,                # 3
    (S.SWITCHED_ON, C.ENABLE_OPERATION): S.OPERATION_ENABLED,          # 4
    (S.OPERATION_ENABLED, C.SWITCH_ON): S.SWITCHED_ON,                 # 5
    (S.SWITCHED_ON, C.SHUTDOWN): S.READY_TO_SWITCH_ON,                 # 6
    (S.READY_TO_SWITCH_ON, C.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,   # 7
    (S.READY_TO_SWITCH_ON, C.QUICK_STOP): S.SWITCH_ON_DISABLED,        # 7
    (S.OPERATION_ENABLED, C.SHUTDOWN): S.READY_TO_SWITCH_ON,           # 8
    (S.OPERATION_ENABLED, C.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,    # 9
    (S.SWITCHED_ON, C.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,          # 10
    (S.SWITCHED_ON, C.QUICK_STOP): S.SWITCH_ON_DISABLED,               # 10
    (S.OPERATION_ENABLED, C.QUICK_STOP): S.QUICK_STOP_ACTIVE,          # 11
    (S.QUICK_STOP_ACTIVE, C.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,    # 12
    (S.QUICK_STOP_ACTIVE, C.ENABLE_OPERATION): S.OPERATION_ENABLED,    # 16
}
del S, C

_STATUSWORD = {
    State.NOT_READY: 0x00, State.SWITCH_ON_DISABLED: 0x40, State.READY_TO_SWITCH_ON: 0x31,
    State.SWITCHED_ON: 0x33, State.OPERATION_ENABLED: 0x37, State.QUICK_STOP_ACTIVE: 0x17,
    State.FAULT_REACTION_ACTIVE: 0x1F, State.FAULT: 0x08,
}


def state_of(statusword: int) -> Optional[State]:
    """Decode a statusword; None if it matches no state."""
    for state in State:
        mask, value = state.value
        if statusword & mask == value:
            return state
    return None


def statusword(state: State) -> int:
    """Statusword a drive reports in ``state`` (bit 4 voltage enabled, bit 9 remote)."""
    return _STATUSWORD[state] | STATUS_REMOTE


def command_of(controlword: int) -> Optional[Command]:
    """Decode a controlword into its command (fault reset aside); None if none matches."""
    for command in Command:
        mask, value = command.value
        if controlword & mask == value:
            return command
    return None


def is_fault_reset(controlword: int, previous: int) -> bool:
    """Fault reset is the rising edge of controlword bit 7."""
    return bool(controlword & FAULT_RESET_BIT) and not previous & FAULT_RESET_BIT


def transition(state: State, controlword: int, previous: int) -> State:
    """Drive side: the state after receiving ``controlword`` (``previous`` was the last one)."""
    if state is State.FAULT:
        return State.SWITCH_ON_DISABLED if is_fault_reset(controlword, previous) else state
    return TRANSITIONS.get((state, command_of(controlword)), state)


def next_controlword(state: State, target: State, previous: int) -> Optional[int]:
    """
    Master side: the controlword for the next step from ``state`` towards ``target``.

    In FAULT the step is the fault reset edge: bit 7 cleared first if
    ``previous`` had it set. None when already there, when the drive must get
    there by itself (NOT_READY, FAULT_REACTION_ACTIVE), or when no path exists.
    """
    if state is target:
        return None
    if state is State.FAULT:
        return previous & ~FAULT_RESET_BIT if previous & FAULT_RESET_BIT else FAULT_RESET_BIT
    first_step = {state: None}
    queue = deque([state])
    while queue:
        here = queue.popleft()
        for (source, command), there in TRANSITIONS.items():
            if source is here and there not in first_step:
                first_step[there] = first_step[here] or command
                if there is target:
                    return first_step[there].controlword
                queue.append(there)
    return None
