"""Joint names made unique by one rule, and walks up a skeleton's hierarchy."""

from __future__ import annotations

import numpy as np
import pytest

from motionconv import Skeleton
from motionconv import rotations as rot
from motionconv.model.names import unique_names


def test_later_duplicates_get_the_smallest_free_number():
    # "a" three times beside a name that already ends in _2: the 2 is taken, so 3 and 4.
    names, renamed = unique_names(["a", "a", "a_2", "a", "b"])
    assert names == ["a", "a_3", "a_2", "a_4", "b"]
    assert renamed == {"a_3": "a", "a_4": "a"}
    assert len(set(names)) == len(names)


def test_unique_names_keep_names_that_are_already_unique():
    assert unique_names(["Hips", "Spine"]) == (["Hips", "Spine"], {})


def tree() -> Skeleton:
    """0 root -> 1 spine -> 2 chest -> 3 head; 0 root -> 4 leg."""
    return Skeleton(
        names=("root", "spine", "chest", "head", "leg"),
        parents=np.array([-1, 0, 1, 2, 0]),
        rest_translations=np.ones((5, 3)),
        rest_rotations=rot.identity_quaternions((5,)),
    )


def test_ancestors_run_from_the_joint_to_its_root():
    assert tree().ancestors(3) == [3, 2, 1, 0]
    assert tree().ancestors(0) == [0]


@pytest.mark.parametrize(
    "top, bottom, expected",
    [(0, 3, [0, 1, 2, 3]), (1, 2, [1, 2]), (2, 2, [2]), (4, 3, None), (3, 0, None)],
)
def test_path_runs_down_from_top_to_bottom(top, bottom, expected):
    assert tree().path(top, bottom) == expected
