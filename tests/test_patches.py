"""Patch grouping (objcat.segment.patches) on real Kinect frames of mOSD learn."""

from __future__ import annotations

import numpy as np
import pytest

from objcat.errors import InputError
from objcat.io import read_cloud
from objcat.scene.evaluate import evaluate_frame, ground_truth
from objcat.scene.pipeline import ScenePipeline
from objcat.segment.candidates import CandidateExtractor


def _extracted(path, segmenter: str) -> tuple[int, int, int]:
    """(objects, extracted at IoU >= 0.5, candidates) of one frame."""
    cloud = read_cloud(path)
    result = ScenePipeline(CandidateExtractor(segmenter=segmenter)).run(cloud)
    score = evaluate_frame(result, ground_truth(cloud, path))
    return (len(score.objects), sum(o[4] >= 0 for o in score.objects),
            len(score.detections))


def test_stacked_boxes_become_one_candidate_each(mosd_learn):
    """learn17: a box lying on a bigger box. Euclidean clusters see one object; the
    concave edge between the upper box's faces and the lower box's top splits them."""
    path = mosd_learn / "learn17.pcd"
    assert _extracted(path, "clusters")[1] < 2
    objects, extracted, candidates = _extracted(path, "patches")
    assert objects == extracted == candidates == 2


def test_isolated_objects_are_not_split(mosd_learn):
    """learn40 (mugs and a tin) and learn4 (boxes): convex and curved objects stay whole."""
    for name in ("learn40.pcd", "learn4.pcd"):
        objects, extracted, candidates = _extracted(mosd_learn / name, "patches")
        assert objects == extracted == candidates


def test_split_candidates_cover_the_cluster(mosd_learn):
    """Splitting only redistributes a cluster's points: every point of the clusters'
    candidates is in exactly one candidate of the patch segmenter."""
    cloud = read_cloud(mosd_learn / "learn20.pcd")
    whole = CandidateExtractor(segmenter="clusters").extract(cloud)
    parts = CandidateExtractor(segmenter="patches").extract(cloud)
    assert len(parts.candidates) > len(whole.candidates)
    merged = np.concatenate([c.indices for c in parts.candidates])
    assert len(np.unique(merged)) == len(merged)  # disjoint
    before = np.concatenate([c.indices for c in whole.candidates])
    assert np.isin(merged, before).all()
    assert len(merged) >= 0.98 * len(before)


def test_unknown_segmenter_is_an_input_error():
    with pytest.raises(InputError, match="segmenter"):
        CandidateExtractor(segmenter="lccp")


def test_unorganized_cloud_keeps_its_clusters(mosd_learn):
    """An unorganized cloud (no pixel grid, so no patches) still gets candidates: the
    patch segmenter falls back to the Euclidean clusters."""
    from objcat.cloud import Cloud

    cloud = read_cloud(mosd_learn / "learn2.pcd")
    flat = cloud.flat()
    keep = np.isfinite(flat).all(axis=1)
    unorganized = Cloud(points=flat[keep][::2].copy())
    both = [CandidateExtractor(segmenter=s).extract(unorganized)
            for s in ("patches", "clusters")]
    assert len(both[0].candidates) == len(both[1].candidates) >= 1


def test_frame_without_support_plane_has_no_candidates():
    """A wall straight ahead (normals along the optical axis, none facing up) holds no
    support plane: the extraction is empty, not an error."""
    from objcat.cloud import Cloud

    v, u = np.mgrid[0:240, 0:320].astype(np.float32)
    points = np.stack([(u - 160) / 300, (v - 120) / 300, np.full_like(u, 1.5)], axis=-1)
    found = CandidateExtractor().extract(Cloud(points=points))
    assert found.supports == [] and found.candidates == []


def test_cloud_behind_the_camera_is_one_clear_error():
    """Points at z < 0 are not in the optical frame (z forward): the box filter keeps
    none of them, and the error says why instead of 'no valid points'."""
    from objcat.cloud import Cloud

    v, u = np.mgrid[0:120, 0:160].astype(np.float32)
    points = np.stack([(u - 80) / 150, (v - 60) / 150, np.full_like(u, -1.2)], axis=-1)
    with pytest.raises(InputError, match="optical frame"):
        CandidateExtractor().extract(Cloud(points=points))
