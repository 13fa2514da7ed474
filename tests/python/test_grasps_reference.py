"""The grasp planner's speed-ups keep its answer: the grasp sets of a few parts equal the
ones the planner gave before them (tests/python/data/grasps_reference.npz, written by
tests/python/_grasp_reference.py at main 90c9f46), poses and widths to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest
from _grasp_reference import REFERENCE, grasp_sets

pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def sets():
    return grasp_sets()


def test_grasp_sets_match_the_reference(sets):
    ref = np.load(REFERENCE)
    names = sorted({k.split("|")[0] for k in ref.files})
    assert set(names) == set(sets), "the reference and the test parts differ"
    for name in names:
        poses, widths, scores = sets[name]
        assert len(widths) > 0, name
        assert poses.shape == ref[f"{name}|poses"].shape, name
        np.testing.assert_allclose(poses, ref[f"{name}|poses"], rtol=0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(widths, ref[f"{name}|widths"], rtol=0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(scores, ref[f"{name}|scores"], rtol=0, atol=1e-9, err_msg=name)
