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


def test_pieces_longer_than_max_len_are_not_judged():
    """A cubic bridge is judged only over ``max_len`` frames (the labeller passes 0.4
    gait cycle; over a whole cycle it exchanged two rightly voted knees of CMU 08_02)."""
    hip, wrist = _tracks(seed=3)
    # pieces of 10, 12, 9 and 59 frames, the 9-frame pair exchanged
    dets, ids, labels, truth = _dets(hip, wrist, cuts=[10, 22, 31], swap_piece=2)
    assert label_mod._continuity_swaps(labels, dets, ids, max_len=9) == truth
    assert label_mod._continuity_swaps(labels, dets, ids, max_len=8) == labels


def _ids(spans, n=90):
    """Per-frame tracklet ids of tracklets ``k`` present over ``spans[k] = (a, b)``."""
    return [np.array([k for k, (a, b) in enumerate(spans) if a <= t < b], int) for t in range(n)]


def test_vote_exchanges_take_the_pair_with_more_votes():
    """CMU 35_01 at 45 deg, depth occlusion: the greedy assignment gave the wrist
    (39 wrist / 51 hip votes) the hip and the hip (35 hip / 21 wrist) the wrist: 72
    votes, against 74 the right way round."""
    votes = np.zeros((2, 13))
    votes[0, WRIST], votes[0, HIP] = 39, 51
    votes[1, HIP], votes[1, WRIST] = 35, 21
    ids = _ids([(0, 90), (2, 90)])
    out = label_mod._vote_exchanges({0: HIP, 1: WRIST}, votes, ids)
    assert out == {0: WRIST, 1: HIP}
    # already the better way round: left alone
    assert label_mod._vote_exchanges({0: WRIST, 1: HIP}, votes, ids) == {0: WRIST, 1: HIP}


def test_vote_exchanges_never_put_a_joint_twice_in_a_frame():
    """A third tracklet holds the wrist where the first would take it: no exchange."""
    votes = np.zeros((3, 13))
    votes[0, WRIST], votes[0, HIP] = 39, 51
    votes[1, HIP], votes[1, WRIST] = 35, 21
    votes[2, WRIST] = 10
    # tracklet 2 holds the wrist over frames 50-89 and tracklet 1 over 0-44; tracklet 0
    # (frames 0-59) would take the wrist from 1 and so meet 2 in frames 50-59
    ids = _ids([(0, 60), (0, 45), (50, 90)])
    labels = {0: HIP, 1: WRIST, 2: WRIST}
    assert label_mod._vote_exchanges(labels, votes, ids) == labels


def _dets_cut(tracks, cuts, wrong):
    """Detections and ids of ``tracks`` ``{joint: (n, 2)}``, each cut at its own
    ``cuts[joint]``; the pieces ``wrong`` (``(joint, piece index)``) labelled as the
    other joint."""
    n = len(next(iter(tracks.values())))
    dets, ids = [np.zeros((0, 2)) for _ in range(n)], [np.zeros(0, int) for _ in range(n)]
    labels, truth, k = {}, {}, 0
    for joint, xy in tracks.items():
        edges = [0, *cuts[joint], n]
        for p, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
            for t in range(a, b):
                dets[t] = np.vstack([dets[t], xy[t]])
                ids[t] = np.append(ids[t], k)
            truth[k] = joint
            labels[k] = (WRIST if joint == HIP else HIP) if (joint, p) in wrong else joint
            k += 1
    return dets, ids, labels, truth


def test_a_crossing_in_three_pieces_for_two_joints_is_put_back():
    """CMU 39_10 at 30 deg, 120 Hz: the hip's track broke twice at the crossing (9 and
    36 frames), the wrist's once (41 frames), all three pieces labelled the other way.
    Exchanging the two long pieces clashes with the hip's first piece, which takes the
    hip's label with them."""
    hip, wrist = _tracks(seed=4)
    dets, ids, labels, truth = _dets_cut(
        {HIP: hip, WRIST: wrist},
        {HIP: [14, 18, 31], WRIST: [16, 31]},
        wrong={(HIP, 1), (HIP, 2), (WRIST, 1)},
    )
    assert labels != truth
    assert label_mod._continuity_swaps(labels, dets, ids) == truth


def _model(tracks, n=90, offset=(30.0, -12.0)):
    """A fitted template (n, 13, 2) px: each joint's true path shifted by a constant
    (the template's proportions are not the walker's), the others far away."""
    m = np.full((n, 13, 2), 1e4)
    for j, xy in tracks.items():
        m[:, j] = xy + np.asarray(offset)
    return m


def test_motion_exchanges_tell_a_swinging_wrist_from_a_hip():
    """CMU 35_01 at 45 deg, 120 Hz, depth occlusion: the votes barely told the right
    wrist (157 wrist / 196 hip) from the right hip (79 / 98, its track broken in two),
    and the wrist took the hip.  The wrist swings, the hip does not: exchanged."""
    hip, wrist = _tracks(seed=2)
    spans = [(0, 90), (0, 60), (62, 90)]  # the wrist; the hip in two pieces
    ids = _ids(spans)
    xy = {0: wrist, 1: hip, 2: hip}
    dets = [np.array([xy[k][t] for k in i]).reshape(-1, 2) for t, i in enumerate(ids)]
    votes = np.zeros((3, 13))
    votes[0, WRIST], votes[0, HIP] = 157, 196
    votes[1, WRIST], votes[1, HIP] = 60, 75
    votes[2, WRIST], votes[2, HIP] = 19, 23
    model = _model({HIP: hip, WRIST: wrist})
    wrong = {0: HIP, 1: WRIST, 2: WRIST}
    right = {0: WRIST, 1: HIP, 2: HIP}
    assert label_mod._motion_exchanges(wrong, votes, dets, ids, model) == right
    assert label_mod._motion_exchanges(right, votes, dets, ids, model) == right
    # votes that do tell them apart (the exchange would lose a third of them): kept
    clear = votes.copy()
    clear[0, WRIST] = 60
    assert label_mod._motion_exchanges(wrong, clear, dets, ids, model) == wrong


def test_complete_gives_a_long_track_its_joint_from_a_scrap():
    """CMU 35_01 at 45 deg, 120 Hz: the near knee, one tracklet through all 358 frames,
    was left unlabelled while a 40-frame piece of the far knee held its label; the
    scrap gives the label up.  A holder a quarter as long as the track keeps it."""
    knee = _tracks(seed=3)[0]
    model = _model({HIP: knee})
    for scrap, taken in (((30, 50), True), ((30, 60), False)):
        ids = _ids([(0, 90), scrap])
        xy = {0: knee, 1: knee + 40.0}
        dets = [np.array([xy[k][t] for k in i]).reshape(-1, 2) for t, i in enumerate(ids)]
        lengths = np.array([90, scrap[1] - scrap[0]])
        out = label_mod._complete({1: HIP}, dets, ids, lengths, model, 100.0)
        assert out == ({0: HIP} if taken else {1: HIP}), (scrap, out)


def test_wrist_hip_check_puts_the_swinging_dot_on_the_wrist():
    """The labelled right wrist barely moves about the head while the labelled right
    hip swings: exchanged; the right way round, or with too few common frames, kept."""
    n = 60
    t = np.arange(n, dtype=float)
    head = np.stack([300 + 0 * t, 100 + np.cos(2 * np.pi * t / 15)], 1)
    swing = head + np.stack(
        [25 * np.sin(2 * np.pi * t / 30), 150 + 4 * np.cos(2 * np.pi * t / 30)], 1
    )
    still = head + np.stack([2 * np.sin(2 * np.pi * t / 30), 160 + 0 * t], 1)
    ids = _ids([(0, n), (0, n), (0, n)], n)
    xy = {0: head, 1: swing, 2: still}
    dets = [np.array([xy[k][i] for k in ids[i]]).reshape(-1, 2) for i in range(n)]
    r_wrist, r_hip = 5, 7
    wrong = {0: 0, 1: r_hip, 2: r_wrist}
    right = {0: 0, 1: r_wrist, 2: r_hip}
    assert label_mod._wrist_hip_check(wrong, dets, ids) == right
    assert label_mod._wrist_hip_check(right, dets, ids) == right
    assert label_mod._wrist_hip_check(wrong, dets, ids, min_frames=n + 1) == wrong


def test_a_hip_piece_that_swings_like_a_wrist_takes_the_wrist_label():
    """The far hip is never seen; a piece of the far wrist carries its label and moves
    3x the near hip about the head: it takes the free wrist label (or, where the wrist
    is held in its frames, loses the hip's)."""
    n = 60
    t = np.arange(n, dtype=float)
    head = np.stack([300 + 0 * t, 100 + np.cos(2 * np.pi * t / 15)], 1)
    near_hip = head + np.stack([3 * np.sin(2 * np.pi * t / 30), 160 + 0 * t], 1)
    wrist = head + np.stack(
        [20 * np.sin(2 * np.pi * t / 30), 150 + 3 * np.cos(2 * np.pi * t / 30)], 1
    )
    ids = _ids([(0, n), (0, n), (0, 30), (30, n)], n)
    xy = {0: head, 1: near_hip, 2: wrist, 3: wrist}
    dets = [np.array([xy[k][i] for k in ids[i]]).reshape(-1, 2) for i in range(n)]
    r_hip, l_hip, l_wrist = 7, 8, 6
    got = label_mod._hip_pieces({0: 0, 1: r_hip, 2: l_hip, 3: l_wrist}, dets, ids)
    assert got == {0: 0, 1: r_hip, 2: l_wrist, 3: l_wrist}
    # the wrist held in the piece's frames: the piece loses the hip label
    ids2 = _ids([(0, n), (0, n), (0, 30), (0, n)], n)
    xy2 = {0: head, 1: near_hip, 2: wrist, 3: wrist + 1.0}
    dets2 = [np.array([xy2[k][i] for k in ids2[i]]).reshape(-1, 2) for i in range(n)]
    got = label_mod._hip_pieces({0: 0, 1: r_hip, 2: l_hip, 3: l_wrist}, dets2, ids2)
    assert got == {0: 0, 1: r_hip, 3: l_wrist}
    # a hip that moves like the other hip is left alone
    xy3 = {0: head, 1: near_hip, 2: near_hip + 40.0, 3: wrist}
    dets3 = [np.array([xy3[k][i] for k in ids[i]]).reshape(-1, 2) for i in range(n)]
    labels = {0: 0, 1: r_hip, 2: l_hip, 3: l_wrist}
    assert label_mod._hip_pieces(labels, dets3, ids, min_frames=10) == labels


def test_a_piece_that_runs_on_into_the_mirror_joint_takes_its_label():
    """CMU 35_01 at 30 deg, 30 fps, depth occlusion: the right wrist's first 11 frames
    carried the left wrist's label (the left wrist hidden) and ran on into the right
    wrist's track, while the left wrist's own track began 40 px away."""
    n = 40
    t = np.arange(n, dtype=float)
    r = np.stack([300 + 2.0 * t, 200 + 0 * t], 1)  # one dot moving right, 2 px a frame
    left = np.stack([260 + 0 * t, 220 + 0 * t], 1)
    ids = _ids([(0, 11), (11, n), (11, n)], n)
    xy = {0: r, 1: r, 2: left}
    dets = [np.array([xy[k][i] for k in ids[i]]).reshape(-1, 2) for i in range(n)]
    r_wrist, l_wrist = 5, 6
    got = label_mod._mirror_joins({0: l_wrist, 1: r_wrist, 2: l_wrist}, dets, ids)
    assert got == {0: r_wrist, 1: r_wrist, 2: l_wrist}
    # the right way round already: left alone
    ok = {0: r_wrist, 1: r_wrist, 2: l_wrist}
    assert label_mod._mirror_joins(ok, dets, ids) == ok
    # the left wrist's track begins as near as the right's: no plain evidence, kept
    xy2 = {0: r, 1: r - np.array([0.0, 3.0]), 2: r + np.array([0.0, 3.0])}
    dets2 = [np.array([xy2[k][i] for k in ids[i]]).reshape(-1, 2) for i in range(n)]
    wrong = {0: l_wrist, 1: r_wrist, 2: l_wrist}
    assert label_mod._mirror_joins(wrong, dets2, ids) == wrong
