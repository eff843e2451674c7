"""COCO export with 67 keypoints, the COCO-WholeBody reader (27 wild keypoints), and the lab/wild sampler."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anatomocap.core.dataset.coco import Annotation, ImageRecord, from_coco, to_coco, wholebody_records
from anatomocap.core.dataset.sampler import LAB, WILD, MixedSampler
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.markerset import KEYPOINTS67


def _record(labelled: dict[str, tuple[float, float, int]], name: str = "a.png") -> ImageRecord:
    keypoints = np.zeros((67, 3))
    for label, value in labelled.items():
        keypoints[KEYPOINTS67.index(label)] = value
    return ImageRecord(file_name=name, size_px=(640, 480), source="lab",
                       annotations=(Annotation(keypoints, np.array([10.0, 20.0, 110.0, 220.0])),), camera="cam01",
                       frame=7, trial="walk")


def test_coco_export_round_trip_and_unlabelled_zeros():
    document = to_coco([_record({"RASIS": (100.25, 200.5, 2), "LPSIS": (90.0, 210.0, 1)})], info={"simulated": True})
    json.dumps(document)
    assert document["categories"][0]["keypoints"] == list(KEYPOINTS67)
    annotation = document["annotations"][0]
    assert len(annotation["keypoints"]) == 201 and annotation["num_keypoints"] == 2
    assert annotation["bbox"] == [10.0, 20.0, 100.0, 200.0]
    triplets = np.array(annotation["keypoints"]).reshape(67, 3)
    assert triplets[KEYPOINTS67.index("RASIS")].tolist() == [100.25, 200.5, 2]
    assert triplets[KEYPOINTS67.index("LPSIS"), 2] == 1
    assert (triplets[[KEYPOINTS67.index("C7"), KEYPOINTS67.index("nose")]] == 0).all()
    assert document["info"]["simulated"] is True and "opencv" in document["info"]["pixel_convention"]
    back = from_coco(document)
    assert back[0].camera == "cam01" and back[0].frame == 7
    np.testing.assert_array_equal(back[0].annotations[0].keypoints, triplets)


def test_a_dataset_without_labelled_keypoints_is_refused():
    with pytest.raises(InvalidDataset, match="has a labelled keypoint"):
        to_coco([_record({}), _record({}, "b.png")])
    with pytest.raises(InvalidDataset, match="no image"):
        to_coco([])
    document = to_coco([_record({"C7": (1, 2, 2)})])
    document["categories"][0]["keypoints"] = document["categories"][0]["keypoints"][:17]
    with pytest.raises(InvalidDataset, match="not the 67"):
        from_coco(document)


def _wholebody_annotation(image_id: int, **overrides) -> dict:
    body = np.zeros((17, 3))
    body[0] = (50, 40, 2)         # nose
    body[11] = (60, 120, 1)       # left hip, occluded
    foot = np.zeros((6, 3))
    foot[5] = (70, 230, 2)        # right heel
    left_hand, right_hand = np.zeros((21, 3)), np.zeros((21, 3))
    left_hand[5] = (30, 150, 2)   # left forefinger1 (index MCP)
    left_hand[4] = (25, 160, 2)   # thumb tip: not a wild keypoint
    right_hand[17] = (90, 155, 2)  # right pinky_finger1
    annotation = {"id": image_id * 10, "image_id": image_id, "category_id": 1, "iscrowd": 0, "bbox": [10, 5, 100, 240],
                  "keypoints": body.reshape(-1).tolist(), "foot_kpts": foot.reshape(-1).tolist(),
                  "lefthand_kpts": left_hand.reshape(-1).tolist(), "righthand_kpts": right_hand.reshape(-1).tolist(),
                  "face_kpts": [0] * 204}
    annotation.update(overrides)
    return annotation


def test_wholebody_maps_to_the_27_wild_keypoints():
    document = {"images": [{"id": 1, "file_name": "000001.jpg", "width": 200, "height": 300},
                           {"id": 2, "file_name": "000002.jpg", "width": 200, "height": 300},
                           {"id": 3, "file_name": "000003.jpg", "width": 200, "height": 300}],
                "annotations": [_wholebody_annotation(1), _wholebody_annotation(2, iscrowd=1),
                                _wholebody_annotation(3, keypoints=[0] * 51, foot_kpts=[0] * 18,
                                                      lefthand_kpts=[0] * 63, righthand_kpts=[0] * 63)]}
    records = wholebody_records(document)
    assert [r.file_name for r in records] == ["000001.jpg"]
    keypoints = records[0].annotations[0].keypoints
    expected = {"nose": (50, 40, 2), "left_hip": (60, 120, 1), "right_heel": (70, 230, 2),
                "left_forefinger1": (30, 150, 2), "right_pinky_finger1": (90, 155, 2)}
    for label, value in expected.items():
        assert keypoints[KEYPOINTS67.index(label)].tolist() == list(value), label
    assert int(np.sum(keypoints[:, 2] > 0)) == len(expected)
    assert (keypoints[:40] == 0).all()
    np.testing.assert_array_equal(records[0].annotations[0].box_px, [10, 5, 110, 245])
    bad = {"images": document["images"], "annotations": [_wholebody_annotation(1, foot_kpts=[1, 2, 3])]}
    with pytest.raises(InvalidDataset, match="foot_kpts"):
        wholebody_records(bad)
    with pytest.raises(InvalidDataset, match="not a COCO document"):
        wholebody_records({"people": []})


def test_sampler_mixes_at_the_set_ratio_and_is_a_pure_function_of_the_batch():
    sampler = MixedSampler(n_lab=37, n_wild=11, batch_size=8, lab_share=0.8, seed=4)
    batches = [sampler.batch(i) for i in range(100)]
    lab = [sum(source == LAB for source, _ in batch) for batch in batches]
    assert sum(lab) == 640 and set(lab) <= {6, 7} and all(len(b) == 8 for b in batches)
    stream = [index for batch in batches for source, index in batch if source == LAB]
    assert sorted(stream[:37]) == list(range(37)) and sorted(stream[37:74]) == list(range(37))
    wild = [index for batch in batches for source, index in batch if source == WILD]
    assert sorted(wild[:11]) == list(range(11))
    again = MixedSampler(n_lab=37, n_wild=11, batch_size=8, lab_share=0.8, seed=4)
    assert again.batch(57) == batches[57]
    assert MixedSampler(37, 11, 8, 0.8, seed=5).batch(0) != batches[0]
    assert all(source == LAB for source, _ in MixedSampler(5, 0, 4, 1.0).batch(3))
    with pytest.raises(InvalidDataset, match="wild images"):
        MixedSampler(5, 0, 8, 0.8)
    with pytest.raises(InvalidConfig):
        MixedSampler(5, 5, 0, 0.5)
