"""StallLedger: every stall recorded with its test, reported, and failing beyond the budget."""
from needle_testing.stalls import StallLedger
import pytest


def test_stalls_within_the_budget_pass_and_are_reported(capsys):
    ledger = StallLedger(budget=2)
    ledger.record('SYNC 40 ms late')
    ledger.record('drive fault on a missed heartbeat')
    ledger.check()
    assert 'stall 2 of a budget of 2' in capsys.readouterr().out
    report = ledger.report()
    assert report.startswith('2 stall(s) against a budget of 2')
    assert 'test_stalls_within_the_budget_pass_and_are_reported: SYNC 40 ms late' in report


def test_one_stall_beyond_the_budget_fails_naming_them_all():
    ledger = StallLedger(budget=1)
    ledger.record('a')
    ledger.record('b')
    with pytest.raises(AssertionError, match=r'2 stall\(s\) against a budget of 1'):
        ledger.check()
