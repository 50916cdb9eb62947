"""A goal needs a registration of the tracker to needle_base taken after the last goal ended."""
from needle_controller.registration import RegistrationWatch


def test_without_any_registration_no_goal_starts():
    assert 'no registration' in RegistrationWatch('needle_base').problem()


def test_a_registration_lets_goals_start_until_a_goal_ends():
    w = RegistrationWatch('needle_base')
    w.on_registration(10.0, 'needle_base')
    assert w.problem() is None
    w.on_goal_end(12.5)
    why = w.problem()
    assert why is not None and 'the needle moved since' in why and '2.500 s before' in why
    w.on_registration(13.0, 'needle_base')
    assert w.problem() is None


def test_a_registration_stamped_at_the_goal_end_or_earlier_is_not_enough():
    w = RegistrationWatch('needle_base')
    w.on_goal_end(20.0)
    w.on_registration(20.0, 'needle_base')
    assert 'moved since' in w.problem()


def test_a_later_goal_end_wins_and_an_earlier_one_changes_nothing():
    w = RegistrationWatch('needle_base')
    w.on_goal_end(30.0)
    w.on_goal_end(25.0)
    w.on_registration(28.0, 'needle_base')
    assert 'moved since' in w.problem()


def test_a_registration_of_another_frame_is_refused_by_name():
    w = RegistrationWatch('needle_base')
    w.on_registration(1.0, 'aurora')
    assert w.problem() == "the latest registration is of frame 'aurora', not 'needle_base'"
