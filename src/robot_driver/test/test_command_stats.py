"""CommandStats: counters per report and in total; one watchdog stop per silent moving command."""
from robot_driver.command_stats import CommandStats


def test_counts_since_the_last_report_and_in_total():
    stats = CommandStats()
    stats.count('received')
    stats.count('received')
    stats.count('clamped')
    first = stats.since_report()
    assert first['received'] == 2 and first['clamped'] == 1 and first['refused_stale'] == 0
    stats.count('received')
    assert stats.since_report()['received'] == 1
    assert stats.since_report()['received'] == 0
    assert stats.total['received'] == 3 and stats.total['clamped'] == 1


def test_the_watchdog_stops_a_moving_command_once_when_it_is_timeout_old():
    stats = CommandStats()
    stats.commanded(10.0, moving=True)
    assert not stats.check_watchdog(10.2, 0.25)
    assert stats.check_watchdog(10.25, 0.25)
    assert not stats.check_watchdog(10.5, 0.25), 'a second stop for the same silence'
    assert stats.total['watchdog_stops'] == 1
    stats.commanded(11.0, moving=True)
    assert stats.check_watchdog(11.2, 0.1), 'a new moving command is watched again'
    assert stats.total['watchdog_stops'] == 2


def test_no_watchdog_stop_after_a_stop_command_or_a_zeroed_request():
    stats = CommandStats()
    stats.commanded(1.0, moving=False)
    assert not stats.check_watchdog(5.0, 0.1)
    stats.commanded(6.0, moving=True)
    stats.zeroed()
    assert not stats.check_watchdog(9.0, 0.1)
    assert stats.total['watchdog_stops'] == 0
    assert stats.last_command == 6.0
