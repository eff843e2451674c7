"""Non-subject blurring (smooth edges, never inside the subject's box) and silhouette boxes (volumes around
hands, feet and head projected to 2D)."""

from __future__ import annotations

import numpy as np

from anatomocap.core.dataset.blur import BlurConfig, blur_others, box_weight
from anatomocap.core.dataset.boxes import BoxConfig, silhouette_box, sphere_points
from anatomocap.core.dataset.build import DatasetConfig, prepare_frame
from anatomocap.core.dataset.labels import VideoTiming, keypoints67_world, label_session, project_keypoints
from anatomocap.core.dataset.removal import markers_mask
from anatomocap.core.markerset import KEYPOINTS67
from tests.core.dataset.scenes import render_views, rig_for, walking


def _noise(height: int = 120, width: int = 200) -> np.ndarray:
    return np.random.default_rng(5).integers(0, 255, size=(height, width, 3), dtype=np.uint8)


def test_blur_spares_the_subject_box_and_blurs_the_others_smoothly():
    image = _noise()
    subject = np.array([20.0, 10.0, 90.0, 110.0])
    other = np.array([70.0, 20.0, 190.0, 100.0])          # overlaps the subject's box
    out = blur_others(image, other[None], subject, BlurConfig(kernel_px=15, feather_px=10))
    assert np.array_equal(out[10:111, 20:91], image[10:111, 20:91])
    inner = out[35:85, 110:175].astype(float)
    assert inner.std() < 0.5 * image[35:85, 110:175].astype(float).std()
    assert np.array_equal(out[:, :19], image[:, :19]) and np.array_equal(out[105:, 100:], image[105:, 100:])
    weight = box_weight((200, 120), other, 10.0)
    row = weight[60, 95:125]                                   # across the box's left edge inside
    assert np.all(np.diff(weight[60, 60:85]) >= 0) and 0 < weight[60, 75] < 1 and weight[60, 100] == 1
    assert row.max() == 1.0
    assert np.array_equal(blur_others(image, np.zeros((0, 4)), subject), image)


def test_silhouette_box_covers_markers_and_the_reach_of_hands_head_and_feet(shared_data):
    markers, _ = walking(shared_data)
    frames = [150, 400]
    rig = rig_for(markers, frames, size_px=(1920, 1200), focal_px=1500.0, margin_px=200)
    points = keypoints67_world(markers).points
    for camera in rig:
        for frame in frames:
            box = silhouette_box(camera, points[frame])
            pixels, _ = project_keypoints(points[frame][None], camera)
            pixels = pixels[0][np.isfinite(pixels[0]).all(axis=1)]
            assert (pixels.min(axis=0) >= box[:2]).all() and (pixels.max(axis=0) <= box[2:]).all()
            # Fingertips ~18 cm beyond the wrist along the forearm, the top of the head ~12 cm above the
            # head markers' mean, the toes: all inside the box, which the markers alone do not reach.
            extra = []
            for side in ("left", "right"):
                wrist, elbow = points[frame, KEYPOINTS67.index(f"{side}_wrist")], points[frame,
                                                                                        KEYPOINTS67.index(f"{side}_elbow")]
                extra.append(wrist + 0.18 * (wrist - elbow) / np.linalg.norm(wrist - elbow))
            head = np.nanmean(points[frame, [KEYPOINTS67.index(m) for m in ("RTEMP", "RHEAD", "LHEAD", "LTEMP")]],
                              axis=0)
            extra.append(head + np.array([0, 0, 0.12]))
            reach = camera.project(np.array(extra))
            assert (reach >= box[:2] - 0.5).all() and (reach <= box[2:] + 0.5).all()
            area_markers = np.prod(pixels.max(axis=0) - pixels.min(axis=0))
            assert (box[2] - box[0]) * (box[3] - box[1]) > 1.1 * area_markers
    assert np.allclose(np.linalg.norm(sphere_points(64), axis=1), 1.0)
    assert silhouette_box(rig.cameras[0], np.full((67, 3), np.nan), BoxConfig()) is None


def test_prepare_frame_blurs_other_people_but_not_the_subject(shared_data):
    markers, physical = walking(shared_data)
    frame = 300
    rig = rig_for(markers, [frame], size_px=(480, 300), focal_px=400.0, margin_px=60)
    camera = rig.cameras[0]
    labels = label_session(markers, rig, VideoTiming(0.005, time_offset_s=float(markers.time_s[frame])), 1)
    image = render_views(camera, markers, physical, [frame])[0]
    image[:, :] = np.clip(image.astype(int) + np.random.default_rng(1).integers(-40, 40, image.shape), 0,
                          255).astype(np.uint8)                       # texture that a blur visibly changes
    pixels, depth = project_keypoints(physical.points[frame][None], camera)
    subject = silhouette_box(camera, labels.points_world.points[0])
    bystander = np.array([2.0, 2.0, subject[0] - 5, 120.0])           # someone at the left edge
    people = np.array([subject + np.array([-3, -3, 3, 3]), bystander])  # the detector also finds the subject
    cleaned, annotation = prepare_frame(image, camera, labels.view(camera.name), 0, labels.points_world.points[0],
                                        pixels[0], depth[0], DatasetConfig(), people_boxes_px=people)
    np.testing.assert_array_equal(annotation.box_px, subject)
    x1, y1, x2, y2 = (int(v) for v in subject)
    inside = np.zeros(image.shape[:2], bool)
    inside[int(np.ceil(y1)):y2, int(np.ceil(x1)):x2] = True
    mask = markers_mask(camera, pixels[0], depth[0]) > 0
    assert np.array_equal(cleaned[inside & ~mask], image[inside & ~mask])        # subject: only markers removed
    left = cleaned[20:100, 15:int(bystander[2]) - 15].astype(float)
    assert left.std() < 0.6 * image[20:100, 15:int(bystander[2]) - 15].astype(float).std()
