"""Label exchanges between two short simultaneous tracklets, settled by each joint's own
track on both sides (``gaitfit.video.label._continuity_swaps``; CMU 39_10 at 30 deg).

Synthetic tracks with a known truth: a slow "hip" dot and a fast "wrist" dot whose
paths cross; the linker's breaks are imitated by cutting both tracks into pieces around
the crossing, and the two middle pieces are given each other's labels."""

from __future__ import annotations

import importlib

import numpy as np

label_mod = importlib.import_module("gaitfit.video.label")

HIP, WRIST = 8, 5  # r_hip, l_wrist (JOINTS order)


def _tracks(n=90, period=30.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    hip = np.stack(
        [300 + 0.5 * np.sin(2 * np.pi * 2 * t / period), 240 + np.cos(2 * np.pi * 2 * t / period)],
        1,
    )
    wrist = np.stack(
        [300 + 25 * np.sin(2 * np.pi * t / period), 238 + 4 * np.cos(2 * np.pi * t / period)], 1
    )
    return hip + rng.normal(0, 0.3, hip.shape), wrist + rng.normal(0, 0.3, wrist.shape)


def _dets(hip, wrist, cuts, swap_piece=None):
    """Per-frame detections and tracklet ids: the hip and the wrist each cut at ``cuts``
    (frame indices where a new tracklet starts); labels {id: joint}, the pieces
    ``swap_piece`` (an index into the pieces) given the other joint's label."""
    n = len(hip)
    edges = [0, *cuts, n]
    dets, ids = [np.zeros((0, 2)) for _ in range(n)], [np.zeros(0, int) for _ in range(n)]
    labels, truth, k = {}, {}, 0
    for joint, xy in ((HIP, hip), (WRIST, wrist)):
        for p, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
            for t in range(a, b):
                dets[t] = np.vstack([dets[t], xy[t]])
                ids[t] = np.append(ids[t], k)
            truth[k] = joint
            other = WRIST if joint == HIP else HIP
            labels[k] = other if p == swap_piece else joint
            k += 1
    return dets, ids, labels, truth


def test_an_exchanged_pair_of_short_tracklets_is_put_back():
    hip, wrist = _tracks()
    # the wrist crosses the hip near frames 0, 15, 30, ...: pieces 22-30 exchanged
    dets, ids, labels, truth = _dets(hip, wrist, cuts=[14, 22, 31], swap_piece=2)
    assert labels != truth  # the premise
    out = label_mod._continuity_swaps(labels, dets, ids)
    assert out == truth


def test_right_labels_are_left_alone():
    hip, wrist = _tracks(seed=1)
    dets, ids, labels, truth = _dets(hip, wrist, cuts=[14, 22, 31], swap_piece=None)
    assert label_mod._continuity_swaps(labels, dets, ids) == truth


def test_a_whole_video_exchange_has_nothing_to_judge_by():
    hip, wrist = _tracks(seed=2)
    dets, ids, labels, truth = _dets(hip, wrist, cuts=[], swap_piece=0)
    assert labels != truth
    assert label_mod._continuity_swaps(labels, dets, ids) == labels  # unchanged
