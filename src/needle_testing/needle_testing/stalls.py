"""
Host stalls that spoiled a timing trial: counted and reported against a budget.

A trial a stall of the shared host disturbed (a late loop, a SYNC gap, a drive
fault on a missed heartbeat) is repeated, but never silently: each one is
recorded, the module prints them all at its end, and more than the budget
fails the module, because stalls that frequent are a problem of the product
or of its scheduling, not of the host.
"""
import os

import pytest


class StallLedger:
    """The stalls of one test module and its budget."""

    def __init__(self, budget: int):
        self.budget = budget
        self.events = []                        # (test, what)

    def record(self, what: str) -> None:
        """Record a stall that spoiled the running test's trial, and say so."""
        test = os.environ.get('PYTEST_CURRENT_TEST', '?').split(' ')[0]
        self.events.append((test, what))
        print(f'{what}: repeated (stall {len(self.events)} of a budget of {self.budget})')

    def report(self) -> str:
        """Return the stalls recorded, one line each."""
        lines = [f'{len(self.events)} stall(s) against a budget of {self.budget}']
        lines += [f'  {test}: {what}' for test, what in self.events]
        return '\n'.join(lines)

    def check(self) -> None:
        """Fail (AssertionError) if more stalls came than the budget allows."""
        assert len(self.events) <= self.budget, self.report()


def budget_fixture(ledger: StallLedger):
    """Return a module-scoped autouse fixture that reports ``ledger`` at the end and checks it."""
    @pytest.fixture(scope='module', autouse=True)
    def stall_budget():
        yield
        print('\n' + ledger.report())
        ledger.check()
    return stall_budget
