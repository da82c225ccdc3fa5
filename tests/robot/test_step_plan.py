"""The plant's step plan, without Exudyn: rate limits, clamping, interpolation."""

from __future__ import annotations

import pytest

from harness.robot.step_plan import StepPlan, hermite, plan_step, servo_goal, solver_steps


def test_the_servo_references_move_by_at_most_speed_times_h() -> None:
    plan = plan_step(
        (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0),
        refs_start=(0.0, 1.0, -1.0), goal=(0.5, 1.001, -3.0), speed=(2.0, 2.0, 4.0),
        h=0.01, steps=1,
    )  # fmt: skip
    # 0.5 is beyond 2 rad/s * 10 ms; 1.001 is within it; -3 beyond 4 rad/s * 10 ms
    assert plan.refs_end == pytest.approx((0.02, 1.001, -1.04), abs=1e-15)
    assert plan.at(1, 0.01)[2] == plan.refs_end


def test_references_at_their_goal_are_kept_as_they_are() -> None:
    refs = (0.1, 0.2)
    plan = plan_step((0.0,) * 4, (0.0,) * 4, refs, (0.1, 0.2), (1.0, 1.0), 0.01, 1)
    assert plan.refs_end is refs  # the solver thread then sets nothing


def test_the_goal_is_the_target_clamped_to_the_joint_limits() -> None:
    assert servo_goal([-2.0, 0.3, 5.0], [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]) == (-1.0, 0.3, 1.0)


CASES = [(0.01, 0.01, 1), (0.01, 0.0025, 4), (0.01, 0.003, 4), (0.02, 0.01, 2)]


@pytest.mark.parametrize(("h", "nominal", "steps"), CASES)
def test_solver_steps_are_the_fewest_no_longer_than_nominal(h, nominal, steps) -> None:
    assert solver_steps(h, nominal) == steps


def test_the_platform_follows_a_cubic_exactly_inside_a_step() -> None:
    # Hermite interpolation from the poses and rates at both ends reproduces a cubic.
    def roll(t: float) -> float:
        return 0.1 - 0.3 * t + 2.0 * t**2 + 5.0 * t**3

    def rate(t: float) -> float:
        return -0.3 + 4.0 * t + 15.0 * t**2

    t0, h, n = 0.2, 0.01, 4
    a = (roll(t0), -roll(t0), rate(t0), -rate(t0))
    b = (roll(t0 + h), -roll(t0 + h), rate(t0 + h), -rate(t0 + h))
    plan = StepPlan(n, a, b, (0.0,), (1.0,))
    for k in range(1, n + 1):
        r, p, refs = plan.at(k, h / n)
        assert r == pytest.approx(roll(t0 + k * h / n), abs=1e-14)
        assert p == pytest.approx(-roll(t0 + k * h / n), abs=1e-14)
        assert refs == pytest.approx((k / n,), abs=1e-15)  # linear in the references
    assert hermite(a, b, 0.0, h) == (a[0], a[1])
