"""CiA 402 state machine: statusword decoding, drive transitions, master paths."""
import pytest
from robot_driver import cia402
from robot_driver.cia402 import Command, State


@pytest.mark.parametrize('word, state', [
    (0x0000, State.NOT_READY), (0x0250, State.SWITCH_ON_DISABLED),
    (0x0231, State.READY_TO_SWITCH_ON),
    (0x0233, State.SWITCHED_ON), (0x0637, State.OPERATION_ENABLED),
    (0x0217, State.QUICK_STOP_ACTIVE),
    (0x021F, State.FAULT_REACTION_ACTIVE), (0x0208, State.FAULT), (0x0228, State.FAULT)])
def test_statusword_decodes_regardless_of_other_bits(word, state):
    assert cia402.state_of(word) is state


@pytest.mark.parametrize('state', list(State))
def test_statusword_round_trip(state):
    assert cia402.state_of(cia402.statusword(state)) is state


@pytest.mark.parametrize('word, command', [
    (0x06, Command.SHUTDOWN), (0x07, Command.SWITCH_ON), (0x0F, Command.ENABLE_OPERATION),
    (0x00, Command.DISABLE_VOLTAGE), (0x0D, Command.DISABLE_VOLTAGE), (0x02, Command.QUICK_STOP),
    (0x0B, Command.QUICK_STOP), (0x80, None)])
def test_controlword_decodes(word, command):
    assert cia402.command_of(word) is command


def walk(state, target, previous=0):
    """Apply the master's steps to the drive's transition function until target."""
    words = []
    while (word := cia402.next_controlword(state, target, previous)) is not None:
        state, previous = cia402.transition(state, word, previous), word
        words.append(word)
        assert len(words) < 6
    return state, words


def test_enable_from_switch_on_disabled_is_shutdown_switch_on_enable():
    assert walk(State.SWITCH_ON_DISABLED, State.OPERATION_ENABLED) == (State.OPERATION_ENABLED,
                                                                       [0x06, 0x07, 0x0F])


def test_disable_and_quick_stop_and_back():
    assert walk(State.OPERATION_ENABLED, State.SWITCH_ON_DISABLED) == (State.SWITCH_ON_DISABLED,
                                                                       [0x00])
    assert cia402.transition(State.OPERATION_ENABLED, 0x02, 0x0F) is State.QUICK_STOP_ACTIVE
    assert walk(State.QUICK_STOP_ACTIVE, State.OPERATION_ENABLED) == (State.OPERATION_ENABLED,
                                                                      [0x0F])


def test_fault_reset_is_a_rising_edge_of_bit_7():
    assert cia402.transition(State.FAULT, 0x80, 0x80) is State.FAULT          # no edge
    assert cia402.transition(State.FAULT, 0x0F, 0x00) is State.FAULT          # ignored in FAULT
    assert cia402.transition(State.FAULT, 0x80, 0x0F) is State.SWITCH_ON_DISABLED
    # previous controlword had bit 7 set: the master clears it first, then sets it
    assert walk(State.FAULT, State.OPERATION_ENABLED, previous=0x80) == \
        (State.OPERATION_ENABLED, [0x00, 0x80, 0x06, 0x07, 0x0F])


def test_no_command_leaves_fault_reaction_or_not_ready():
    for state in (State.FAULT_REACTION_ACTIVE, State.NOT_READY):
        assert cia402.next_controlword(state, State.OPERATION_ENABLED, 0) is None
        assert cia402.transition(state, 0x0F, 0x07) is state
