import numpy as np
import pytest

from pile_drake.pile.actions import (
    ActionGridSpec,
    effective_length,
    points_in_push_rectangles,
    push_rectangle,
    validate_action,
    validate_actions,
    without_action,
)
from pile_drake.pile.board import Board

BOARD = Board(0.5)


@pytest.mark.parametrize(
    "action, field",
    [
        ([np.nan, 0, 0, 0.1], "'x'"),
        ([0, 0, np.inf, 0.1], "'theta'"),
        ([0, 0, 0, 0.0], "'l'"),
        ([0, 0, 0, -0.1], "'l'"),
        ([0.3, 0, 0, 0.1], "'x'"),
        ([0, -0.26, 0, 0.1], "'y'"),
    ],
)
def test_invalid_actions_name_the_field(action, field):
    with pytest.raises(ValueError, match=field):
        validate_action(action, BOARD)


def test_batch_validation_names_the_row():
    acts = np.array([[0, 0, 0, 0.1], [0, 0, 0, 0.1], [0, 0, 0, np.nan]])
    with pytest.raises(ValueError, match="action 2: .*'l'"):
        validate_actions(acts, BOARD)
    with pytest.raises(ValueError, match="4 fields"):
        validate_action([0, 0, 0], BOARD)


def test_default_grid():
    spec = ActionGridSpec()
    grid = spec.build(BOARD)
    assert grid.shape == (9 * 9 * 8 * 5, 4)
    validate_actions(grid, BOARD)
    assert set(np.round(grid[:, 3], 6)) == {0.04, 0.08, 0.12, 0.16, 0.2}
    assert np.isclose(grid[:, 0].max(), 0.24) and np.isclose(grid[:, 1].min(), -0.24)
    assert len(np.unique(grid, axis=0)) == len(grid)
    assert list(spec.length_bin([0.04, 0.11, 0.5])) == [0, 2, 4]


def test_grid_sizes_are_configurable():
    spec = ActionGridSpec(positions=3, extent=0.1, headings=4, lengths=[0.05, 0.1])
    assert spec.build(BOARD).shape == (3 * 3 * 4 * 2, 4)
    with pytest.raises(ValueError, match="off a board"):
        ActionGridSpec(extent=0.3).build(BOARD)
    with pytest.raises(ValueError, match="lengths"):
        ActionGridSpec(lengths=[0.1, -0.1])


def test_push_rectangle_and_membership():
    act = [0.0, 0.0, np.pi / 2, 0.1]  # push along +y
    rect = push_rectangle(act, 0.08)
    assert np.allclose(rect.min(0), [-0.04, 0.0]) and np.allclose(rect.max(0), [0.04, 0.1])
    pts = np.array([[0.0, 0.05], [0.05, 0.05], [0.0, 0.11], [0.0, -0.01]])
    inside = points_in_push_rectangles(pts, np.array([act]), 0.08)[0]
    assert list(inside) == [True, False, False, False]
    padded = points_in_push_rectangles(pts, np.array([act]), 0.08, pad=0.015)[0]
    assert list(padded) == [True, True, True, True]


def test_effective_length_stops_before_the_rim():
    # pushing +x from x = 0.1 for 0.3 m: the bar stops margin from the rim at 0.25
    assert np.isclose(effective_length([0.1, 0.0, 0.0, 0.3], BOARD, 0.08, 0.015), 0.25 - 0.015 - 0.1)
    # well inside: untouched
    assert effective_length([0.0, 0.0, 0.0, 0.1], BOARD, 0.08, 0.015) == 0.1
    # along the wall, the bar's end limits the push, not its centre
    assert np.isclose(effective_length([0.0, 0.0, np.pi / 2, 0.3], BOARD, 0.08, 0.015), 0.235)


def test_without_action_takes_only_that_push_out_of_the_mask():
    grid = np.array([[0.0, 0.0, 0.0, 0.1], [0.1, 0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 0.1]])
    allowed = np.array([1.0, 1.0, 0.0])
    out = without_action(allowed, grid, [0.1, 0.0, 0.0, 0.1])
    np.testing.assert_array_equal(out, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(allowed, [1.0, 1.0, 0.0])  # a copy: the input is left as it was
    np.testing.assert_array_equal(without_action(out, grid, [0.0, 0.0, 0.0, 0.1]), [0.0, 0.0, 0.0])  # every copy
