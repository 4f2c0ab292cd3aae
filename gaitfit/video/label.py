"""Labelling: which tracklet is which joint.

Image coordinates ``[x, y]`` (px, x right, y down).  A projected template
(:mod:`gaitfit.video.template`: the thesis's Table 3 walker, or the mean real CMU walk
where it fits clearly better) is fitted over azimuth, body proportions (head, arm and
leg lengths: real walkers are not Table 3's), gait phase (constant rhythm; at a known
frame rate a cycle of 0.5-3 s), scale and per-frame translation.  Each frame's dots are
assigned to template joints and each tracklet takes the label most of its frames vote
for; tracklets sharing a label never overlap in time (gap closing across occlusions).
Tracklets the vote left out go to joints left empty in their frames (nearest within
0.6 torso); two simultaneous tracklets are exchanged where the pair holds more votes
the other way round, or where each continues the other's joint's track (short pieces).
The front or back quarter (``az`` or ``180 - az``) goes to the cheaper rhythm unless
the feet's loop runs the other way (:mod:`gaitfit.video.heading`); left and right are
then settled by :mod:`gaitfit.video.sides`.
Stray detections are labelled against a periodic model fitted to the labelled ones
(:func:`label_detections`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..core.trajectory import JOINTS
from ..errors import GaitfitError
from .heading import loop_direction_test, template_loop_area
from .sides import ALPHA, LeftRight, decide_left_right, label_lut, presence
from .template import KINDS, MIRROR, NPH, adapt_template, template2d, template3d

__all__ = ["Labelling", "label", "label_tracks", "label_detections"]


class Labelling(NamedTuple):
    """Result of :func:`label`.

    Attributes:
        labels: ``{tracklet id: joint index}``.
        confidence: ``(13,)`` in 0..1 per joint (share of its frames whose dot the
            template fit also gave it, times the left/right confidence).
        azimuth: fitted viewing azimuth (deg, [0, 360)).
        f: gait frequency (cycles per frame).
        model: ``(frames, 13, 2)`` fitted template of every frame (px).
        phase: ``(frames,)`` smoothed gait phase (cycles).
        scale: px per torso unit.
        left_right: the :class:`LeftRight` decision (after it was applied).
        heading: what chose between the front and the back quarter (``az`` or ``180 -
            az``): ``"rhythm"`` (the cheaper template rhythm) or ``"ankle loop"`` (the
            feet's loop ran the other way round, :mod:`gaitfit.video.heading`).
        heading_p: two-sided p of the ankle-loop test at the view first chosen (1: too
            few cycles to test).
    """

    labels: dict
    confidence: np.ndarray
    azimuth: float
    f: float
    model: np.ndarray
    phase: np.ndarray
    scale: float
    left_right: LeftRight
    heading: str = "rhythm"
    heading_p: float = 1.0


def _masked_median(v, w):
    """Median over the last axis of ``v (..., n)`` where ``w`` (broadcast to ``v``); 0
    where none.  The masked values sort last (+inf); the median's two middle order
    statistics are gathered by flat index (a contiguous sort, no ``take_along_axis``)."""
    vs = np.sort(np.where(w, v, np.inf), axis=-1)
    k = np.broadcast_to(w, vs.shape).sum(axis=-1)
    base = np.arange(k.size) * vs.shape[-1]
    fv, kf = vs.reshape(-1), k.reshape(-1)
    med = 0.5 * (fv[base + np.maximum((kf - 1) // 2, 0)] + fv[base + np.maximum(kf // 2, 0)])
    return np.where(k > 0, med.reshape(k.shape), 0.0)


#: Where :func:`_pad` puts padding (torso units or px): farther than any cap from a dot.
_FAR = 1e6


def _pad(dets, frames, keep=None):
    """Detections of ``frames`` as a padded ``(F, n, 2)`` array and an ``(F, n)`` mask;
    ``keep(t)``: optional per-frame boolean selection of the detections.  Padding sits at
    :data:`_FAR` (so it is never a nearest neighbour within a cap)."""
    sel = [dets[t] if keep is None else dets[t][keep(t)] for t in frames]
    n = max((len(d) for d in sel), default=0)
    D = np.full((len(sel), max(n, 1), 2), _FAR)
    M = np.zeros((len(sel), max(n, 1)), bool)
    for i, d in enumerate(sel):
        D[i, : len(d)] = d
        M[i, : len(d)] = True
    return D, M


#: Frames per block of :func:`_align`: about this many detection-joint distances at a
#: time (~400 KiB per float64 array), so that the working arrays stay in cache
_ALIGN_BLOCK = 50_000


def _align(D, M, T, cap):
    """Chamfer cost of detections against templates, batched over frames.

    ``D (F, n, 2)`` detections with mask ``M (F, n)`` (padding far away, as
    :func:`_pad`); ``T (F or 1, P, 13, 2)`` templates; all in torso units.  Each template
    is translated (median alignment, then three robust refinements: the median residual
    of the detections within ``cap`` of their nearest joint).  Returns cost ``(F, P)``
    (mean capped distance of the dots to their nearest joint plus that of the joints to
    their nearest dot) and translation ``(F, P, 2)``.  Frames are independent: they are
    aligned in blocks (:data:`_ALIGN_BLOCK`), which gives the same numbers.
    """
    F = D.shape[0]
    step = max(1, _ALIGN_BLOCK // max(T.shape[1] * D.shape[1] * 13, 1))
    if F <= step:
        return _align_block(D, M, T, cap)
    out = [_align_block(D[s], M[s], T if T.shape[0] == 1 else T[s], cap) for s in _chunks(F, step)]
    return np.concatenate([c for c, _ in out]), np.concatenate([sh for _, sh in out])


def _align_block(D, M, T, cap):
    """:func:`_align` of one block of frames."""
    D = np.where(M[..., None], D, _FAR)
    F, n = M.shape
    med = _masked_median(D.swapaxes(-1, -2), M[:, None, :])  # (F, 2)
    shift = med[:, None, :] - np.median(T, axis=-2)  # (F, P, 2)
    # layout (F, P, n, 13): the joint axis last, so the nearest-joint reductions run
    # over contiguous memory
    Dx, Dy = D[:, None, :, None, 0], D[:, None, :, None, 1]  # (F, 1, n, 1)
    Tx, Ty = T[..., 0], T[..., 1]  # (F or 1, P, 13)
    cap2 = cap * cap
    P = T.shape[1]
    res = np.empty((F, P, 2, n))
    # flat index of joint 0 of each (frame, template, detection) and (frame, template)
    row = 13 * np.arange(F * P * n)
    tpl = 13 * np.repeat(np.arange(F * P), n)
    for it in range(4):
        Tsx = Tx + shift[..., 0:1]  # (F, P, 13) translated templates
        Tsy = Ty + shift[..., 1:2]
        d2 = Dx - Tsx[:, :, None, :]  # (F, P, n, 13): dx, squared in place below
        dy = Dy - Tsy[:, :, None, :]
        np.multiply(d2, d2, out=d2)
        np.multiply(dy, dy, out=dy)
        np.add(d2, dy, out=d2)
        nn = np.argmin(d2, axis=-1).reshape(-1)  # nearest joint per detection
        if it == 3:
            break
        # its residual (the same difference as above, from the small arrays) and distance
        j = tpl + nn
        res[:, :, 0] = Dx[..., 0] - Tsx.reshape(-1)[j].reshape(F, P, n)
        res[:, :, 1] = Dy[..., 0] - Tsy.reshape(-1)[j].reshape(F, P, n)
        w = d2.reshape(-1)[row + nn].reshape(F, P, 1, n) < cap2
        shift = shift + _masked_median(res, w)
    # the capped distances' minima (min and the cap commute; sqrt is monotonic)
    near = np.minimum(d2.reshape(-1)[row + nn].reshape(F, P, n), cap2)
    nv = np.maximum(M.sum(axis=1), 1)[:, None]
    cost = (np.sqrt(near) * M[:, None, :]).sum(axis=-1) / nv + np.sqrt(
        np.minimum(d2.min(axis=-2), cap2)
    ).mean(axis=-1)
    return cost, shift


def _chunks(n, size):
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def _fit_view(D, M, t3=None):
    """Azimuth (deg) minimising the template cost on the sample frames ``D``, ``M``:
    a 15-deg grid on every other frame and 24 phases, then 2.5-deg steps, 36 phases."""

    def score(az_list, D, M, every):
        out = []
        for az in az_list:
            c, _ = _align(D, M, template2d(az, t3)[None, ::every], 0.3)
            out.append(c.min(axis=1).sum())
        return np.array(out)

    coarse = np.arange(0.0, 360.0, 15.0)
    best = coarse[np.argmin(score(coarse, D[::2], M[::2], 15))]
    fine = best + np.arange(-10.0, 10.1, 2.5)
    return float(fine[np.argmin(score(fine, D, M, 10))] % 360.0)


def _fit_rhythm(D, M, tt, az, t3=None, period_range=(8.0, np.inf), phasors=None):
    """Per-frame phase at ``az`` on frames ``tt``, then a constant rhythm
    ``phi_t = phi0 + f t`` (cycles, f in cycles per frame, the period within
    ``period_range`` frames and at most 4 times the video); returns ``phi0, f`` and the
    template cost of that rhythm on a subsample of the frames.  ``phasors``: a dict that
    keeps the periodogram's ``exp(-4 pi i t f)`` matrices between calls on the same
    frames (the view and its front/back twin)."""
    T = template2d(az, t3)[None, ::10]  # 36 phases
    cs = [_align(D[s], M[s], T, 0.3)[0] for s in _chunks(len(D), 32)]
    c = np.concatenate(cs) if cs else np.zeros((0, 36))
    k = np.argmin(c, axis=1)
    ph = k / 36.0
    wt = np.maximum(np.partition(c, 3, axis=1)[:, 3] - c[np.arange(len(c)), k], 1e-3)
    tt = np.asarray(tt, float)
    n_frames = tt.max() + 1
    # doubled angle: robust to the left/right (half-cycle) ambiguity of a side view
    lo = max(8.0, period_range[0])
    hi = max(2.0 * lo, min(4.0 * n_frames, period_range[1]))
    periods = np.exp(np.linspace(np.log(lo), np.log(hi), 3000))
    f = 1.0 / periods
    zph = wt * np.exp(4j * np.pi * ph)
    z = zph @ _phasor_matrix(phasors, tt, f)
    fbest = f[np.argmax(np.abs(z))]
    fine = fbest * (1 + np.linspace(-0.02, 0.02, 201))
    z = zph @ _phasor_matrix(phasors, tt, fine)
    kb = int(np.argmax(np.abs(z)))
    fbest = fine[kb]
    # choose phi0 or phi0 + 1/2 by template cost; and f, 2 f or f / 2 (a real walker's
    # per-frame phases can make a harmonic win the periodogram), keeping f unless
    # another costs at least 10 % less
    Tf = template2d(az, t3)
    sub = np.arange(0, len(tt), max(1, len(tt) // 40))
    best = None
    for fc in (fbest, 2.0 * fbest, 0.5 * fbest):
        if not lo <= 1.0 / fc <= hi:
            continue
        ph0 = np.angle(zph @ np.exp(-4j * np.pi * tt * fc)) / (4 * np.pi)
        for off in (0.0, 0.5):
            kk = np.rint((ph0 + off + fc * tt[sub]) % 1.0 * NPH).astype(int) % NPH
            c = float(_align(D[sub], M[sub], Tf[kk][:, None], 0.3)[0].sum())
            if best is None or (c < best[0] if fc == best[2] else c < 0.9 * best[0]):
                best = (c, ph0 + off, fc)
    return float(best[1]), float(best[2]), float(best[0])


def _phasor_matrix(cache, tt, f):
    """``exp(-4 pi i outer(tt, f))``, kept in ``cache`` (a dict, or ``None``: not kept)."""
    if cache is None:
        return np.exp(-4j * np.pi * np.outer(tt, f))
    key = (tt.tobytes(), f.tobytes())
    if key not in cache:
        cache[key] = np.exp(-4j * np.pi * np.outer(tt, f))
    return cache[key]


def label_tracks(dets, ids, *, fps=None, facing=None):
    """Label tracklets as joints.  Returns ``(labels, confidence, azimuth, period)``.

    ``dets``/``ids``: per-frame detections (px) and tracklet ids from :func:`gaitfit.video.link.link`;
    ``labels`` maps tracklet id to joint index, ``confidence`` is ``(13,)`` in 0..1,
    azimuth in degrees, period in frames; ``fps`` and ``facing`` as in :func:`label`.
    """
    lab = label(dets, ids, fps=fps, facing=facing)
    return lab.labels, lab.confidence, lab.azimuth, 1.0 / lab.f


def label(
    dets, ids, *, fps: float | None = None, facing: str | None = None, templates=None
) -> Labelling:
    """View, rhythm and tracklet labels (:class:`Labelling`), with the per-frame template
    model that :func:`label_detections` uses to label stray detections.

    ``fps``: the frame rate (Hz), so that the rhythm is read off runs of about a second
    (default: runs of 30 frames).  ``facing``: ``"toward"`` (the walker approaches the camera side) or ``"away"``;
    given, it decides left/right in every oblique view; ``None``: occlusion decides
    when its asymmetry is significant, else the prior ``"toward"`` (as in the thesis's
    45 deg display) -- :func:`decide_left_right`.  ``templates``: the ``(360, 13, 3)``
    walkers tried (:func:`gaitfit.video.template.template3d`), the first the default
    kept unless another fits clearly better (:func:`_fit_proportions`); default the
    thesis's walker and the mean real walk (:data:`gaitfit.video.template.KINDS`).
    """
    if facing not in (None, "toward", "away"):
        raise GaitfitError(f"facing must be 'toward' or 'away', got {facing!r}")
    n_frames = len(dets)
    nid = int(max((i.max() for i in ids if len(i)), default=-1)) + 1
    lengths = np.bincount(np.concatenate([i for i in ids] + [np.zeros(0, int)]), minlength=nid)
    # scale: vertical extent of the figure vs the template's (head to lowest ankle)
    step = max(1, n_frames // 400)
    ext = []
    for t in range(0, n_frames, step):
        D = dets[t][lengths[ids[t]] >= 5]
        if len(D) >= 5:
            ext.append(np.ptp(D[:, 1]))
    if not ext and n_frames < 5:  # no tracklet can last 5 frames
        raise GaitfitError(
            f"the video has only {n_frames} frame{'s' if n_frames != 1 else ''}; a walk needs "
            "at least one gait cycle (about a second) of frames"
        )
    if not ext:
        raise GaitfitError("no frame has 5 or more persistent dots; is this a point-light walker?")
    ext = float(np.median(ext))
    bases = tuple(template3d(k) for k in KINDS) if templates is None else tuple(templates)
    if not bases or any(np.shape(b) != (NPH, 13, 3) for b in bases):
        raise GaitfitError(f"templates must be ({NPH}, 13, 3) arrays (template3d)")
    t3 = bases[0]
    scale = ext / _extent(t3)
    # view: 24 frames spread over the video, persistent dots only
    sample = np.unique(np.linspace(0, n_frames - 1, min(n_frames, 24)).astype(int))
    D, M = _pad(dets, sample, lambda t: lengths[ids[t]] >= 5)
    good = M.sum(axis=1) >= 4
    if not good.any():
        raise GaitfitError("too few frames with dots to find the gait; track a longer video")
    az = _fit_view(D[good] / scale, M[good], t3)
    # the walker (thesis or real) and its body proportions (head, arms, legs), then the
    # view again
    t3 = _fit_proportions(D[good], M[good], az, ext, bases)
    if t3 is not bases[0]:
        scale = ext / _extent(t3)
        az = _fit_view(D[good] / scale, M[good], t3)
    # rhythm: all frames of a short video, else 5 runs of consecutive frames (30, or a
    # second at ``fps``) spread over it (dense runs: no aliasing in the period search),
    # every ``stride``-th frame (about 30 a second); at a known ``fps`` the gait cycle
    # lasts 0.5-3 s (human walking: about 1 s; the thesis's walker 35 / 30 s)
    run = 30 if fps is None else max(30, int(round(fps)))  # frames: about a second
    stride = 1 if fps is None else max(1, int(round(fps / 30.0)))
    if n_frames <= 5 * run:
        tt = np.arange(0, n_frames, stride)
    else:
        starts = np.linspace(0, n_frames - run, 5).astype(int)
        tt = np.unique((starts[:, None] + np.arange(0, run, stride)).ravel())
    prange = (8.0, np.inf) if fps is None else (max(8.0, 0.5 * fps), 3.0 * fps)
    D, M = _pad(dets, tt, lambda t: lengths[ids[t]] >= 3)
    good = M.sum(axis=1) >= 4
    if good.sum() < 3:
        raise GaitfitError("too few frames with dots to find the gait; track a longer video")
    ph = {}  # the periodogram's matrices, shared by the two views
    phi0, f, cost = _fit_rhythm(D[good] / scale, M[good], tt[good], az, t3, prange, ph)
    # a walker centred in the image looks alike from the front and the back quarter
    # (az, 180 - az) in any one frame; only the motion differs: the cheaper rhythm
    # (phase moving forward) wins, and the feet's loop below can overrule it
    back = (180.0 - az) % 360.0
    p2, f2, c2 = _fit_rhythm(D[good] / scale, M[good], tt[good], back, t3, prange, ph)
    quarters = sorted([(cost, az, phi0, f), (c2, back, p2, f2)], key=lambda q: q[0])

    def labelled(az, phi0, f):
        votes, Tt, phase = _vote(dets, ids, nid, scale, az, phi0, f, t3)
        labels, _ = _assign(votes, lengths, ids, n_frames)
        labels = _complete(labels, dets, ids, lengths, Tt, scale)
        labels = _vote_exchanges(labels, votes, ids)
        labels = _motion_exchanges(labels, votes, dets, ids, Tt)
        labels = _continuity_swaps(
            labels,
            dets,
            ids,
            max_len=_BRIDGE_CYCLES / f,
            max_gap=max(8, int(round(_GAP_CYCLES / f))),
        )
        labels = _wrist_hip_check(labels, dets, ids)
        labels = _hip_pieces(labels, dets, ids)
        labels = _mirror_joins(labels, dets, ids)
        return votes, Tt, phase, labels

    (c1, az, phi0, f), other = quarters
    votes, Tt, phase, labels = labelled(az, phi0, f)
    # the feet's loop runs the other way round than the template's at this view: the
    # walker goes the other way (the other quarter), unless its rhythm costs clearly more
    loop, p_loop = loop_direction_test(_positions(labels, dets, ids), 1.0 / f)
    heading = "rhythm"
    if p_loop < ALPHA and loop * template_loop_area(template2d(az, t3)) < 0:
        if other[0] <= _QUARTER_MARGIN * c1:
            _, az, phi0, f = other
            votes, Tt, phase, labels = labelled(az, phi0, f)
            heading = "ankle loop"
    conf = _vote_share(votes, labels, lengths)
    # left/right (orthographic views show a walker and its mirror image at -az alike)
    present = presence(labels, ids, n_frames)
    counts = np.array([len(d) for d in dets])
    lr = decide_left_right(present, az, 1.0 / f, n_detected=counts, facing=facing)
    if lr.swap:
        labels = {k: int(MIRROR[j]) for k, j in labels.items()}
        conf = conf[MIRROR]
        Tt = Tt[:, MIRROR]
        az = (-az) % 360.0
    conf = conf * np.where(np.arange(13) == 0, 1.0, lr.confidence)
    return Labelling(
        labels=labels,
        confidence=conf,
        azimuth=az,
        f=f,
        model=Tt,
        phase=phase,
        scale=scale,
        left_right=lr,
        heading=heading,
        heading_p=p_loop,
    )


#: Longest tracklet (gait cycles) that :func:`_continuity_swaps` judges by bridging.
_BRIDGE_CYCLES = 0.4
#: Longest break (gait cycles; at least 8 frames) a joint's track may have on either
#: side of the judged pieces: 8 frames at 30 fps, ~30 at 120 Hz, where a crossing
#: leaves 1-6 frame scraps between the pieces (CMU 39_10 at 30 deg)
_GAP_CYCLES = 0.25

#: The ankle loop moves the view to the other quarter only where that quarter's rhythm
#: costs at most this much more (08_02 at 30 deg, depth occlusion: 1 % more).
_QUARTER_MARGIN = 1.1


def _positions(labels, dets, ids) -> np.ndarray:
    """``(frames, 13, 2)`` image joints (px) of the labelled tracklets, NaN elsewhere."""
    P = np.full((len(dets), 13, 2), np.nan)
    if not labels:
        return P
    lut = label_lut(labels, ids)
    for t, (d, i) in enumerate(zip(dets, ids, strict=True)):
        if len(i):
            j = lut[i]
            P[t, j[j >= 0]] = d[j >= 0]
    return P


def _extent(t3) -> float:
    """Median height (torso units) of a template from the head to the lower ankle."""
    return float(np.median(t3[:, 0, 1] - t3[:, [11, 12], 1].min(axis=1)))


#: Proportion factors tried by :func:`_fit_proportions` (1 = Table 3's walker).
_PROPORTIONS = {
    "legs": (0.9, 1.0, 1.1, 1.2, 1.3, 1.4),
    "arms": (0.6, 0.7, 0.8, 0.9, 1.0, 1.1),
    "head": (0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1),
}


def _fit_proportions(D, M, az, ext, bases, *, gain=0.03):
    """The walker of ``bases`` (``(360, 13, 3)`` templates) with the head, arm and leg
    proportions that best fit the sample frames ``D`` (px), ``M`` at azimuth ``az``.

    Per base, coordinate descent (two rounds) on the chamfer cost of :func:`_align` in
    px; each frame is scored at its base's best phase (36-phase search) and 10 deg
    either side.  ``bases[0]`` itself is returned unless the cost falls by more than
    ``gain`` (so a Table 3 walker keeps the exact thesis template).
    """

    memo = {}

    def cost(t3, k, ks):
        # the second round of the descent revisits proportions the first one scored
        key = (id(t3), k["legs"], k["arms"], k["head"])
        if key not in memo:
            t = adapt_template(t3, **k)
            s = ext / _extent(t)
            T2 = template2d(az, t)
            c, _ = _align(D / s, M, T2[ks], 0.3)
            memo[key] = float(c.min(axis=1).sum() * s)
        return memo[key]

    c0 = None
    best = (np.inf, None)
    one = {"legs": 1.0, "arms": 1.0, "head": 1.0}
    for b in bases:
        s = ext / _extent(b)
        c, _ = _align(D / s, M, template2d(az, b)[None, ::10], 0.3)
        kb = 10 * np.argmin(c, axis=1)
        ks = (kb[:, None] + np.array([-10, 0, 10])) % NPH  # (F, 3) phases per frame
        k = dict(one)
        cb = cost(b, k, ks)
        if c0 is None:
            c0 = cb
        for _ in range(2):
            for name, grid in _PROPORTIONS.items():
                for v in grid:
                    if v == k[name]:
                        continue
                    c = cost(b, {**k, name: v}, ks)
                    if c < cb:
                        cb, k = c, {**k, name: v}
        if cb < best[0]:
            best = (cb, (b, k))
    if best[0] < (1.0 - gain) * c0:
        b, k = best[1]
        return adapt_template(b, **k)
    return bases[0]


def _vote(dets, ids, nid, scale, az, phi0, f, t3=None):
    """Per-frame assignment of dots to template joints.

    Returns votes ``(tracklets, 13)``, the fitted template of every frame ``(frames, 13,
    2)`` (px, at the frame's smoothed phase, translated to its dots) and that phase
    (cycles, ``(frames,)``).
    """
    n_frames = len(dets)
    Tf = template2d(az, t3)
    cap = 0.25 * scale
    tt = np.arange(n_frames)
    k0 = np.rint((phi0 + f * tt) % 1.0 * NPH).astype(int) % NPH
    loc = np.arange(-6, 7, 3)  # local phase refinement (deg)
    best = np.zeros(n_frames)
    shift = np.zeros((n_frames, 2))
    for s in _chunks(n_frames, 128):
        D, M = _pad(dets, tt[s])
        ks = (k0[s, None] + loc) % NPH
        c, sh = _align(D / scale, M, Tf[ks], 0.3)
        b = np.argmin(c, axis=1)
        best[s] = loc[b]
        shift[s] = sh[np.arange(len(b)), b]
    # a smooth phase (the rhythm may drift): running mean of the per-frame refinements
    from scipy.ndimage import uniform_filter1d

    counts = np.array([len(d) for d in dets])
    off = uniform_filter1d(np.where(counts >= 4, best, 0.0), 31, mode="nearest")
    phase = phi0 + f * tt + off / NPH
    kp = np.rint(phase % 1.0 * NPH).astype(int) % NPH
    kb = (k0 + best.astype(int)) % NPH
    Tt = Tf[kb] * scale + shift[:, None, :] * scale  # (frames, 13, 2) px
    votes = np.zeros((nid, 13))
    for t in range(n_frames):
        D = dets[t]
        if len(D) == 0:
            continue
        d = np.linalg.norm(D[:, None, :] - Tt[t][None, :, :], axis=-1)  # (n, 13)
        aug = np.concatenate([d, np.full((len(D), len(D)), cap)], axis=1)
        r, cidx = linear_sum_assignment(aug)
        m = cidx < 13
        np.add.at(votes, (ids[t][r[m]], cidx[m]), 1.0)
    return votes, (Tf[kp] + shift[:, None, :]) * scale, phase


def _fill(dets, lab, model, phase, *, nharm=4, gate=(3.0, 8.0), reject=2.0, off_share=0.25):
    """Label stray detections (of tracklets too short to vote) against a periodic model.

    ``lab``: per-frame joint index of each detection (-1 = unlabelled), updated in place.
    The model of joint j in frame t is the template ``model[t, j]`` (px) plus a residual
    that is a Fourier series (``nharm`` harmonics) in the gait phase ``phase[t]``, fitted
    to the labelled positions, plus a per-frame translation; each frame's unlabelled dots
    go to its empty joints by Hungarian assignment within a gate of
    ``clip(1.5 + 4 sd, *gate)`` px (sd: the joint's robust residual sd).  Joints with too
    few labelled frames are not filled.
    """
    n = len(dets)
    L = np.full((n, 13, 2), np.nan)
    for t in range(n):
        ok = lab[t] >= 0
        L[t, lab[t][ok]] = dets[t][ok]
    ang = 2 * np.pi * np.outer(phase, np.arange(1, nharm + 1))
    B = np.concatenate([np.ones((n, 1)), np.cos(ang), np.sin(ang)], axis=1)  # (n, 2K+1)
    have = np.isfinite(L[..., 0])
    fit = have.sum(axis=0) >= max(12, 3 * B.shape[1])
    delta = np.zeros((n, 2))
    R = np.zeros((n, 13, 2))
    sd = np.full(13, np.inf)
    for _ in range(2):
        Y = L - model - delta[:, None, :]
        for j in np.nonzero(fit)[0]:
            v = have[:, j]
            w = v.copy()
            for _ in range(2):
                coef = np.linalg.lstsq(B[w], Y[w, j], rcond=None)[0]
                e = np.linalg.norm(Y[v, j] - B[v] @ coef, axis=1)
                mad = 1.4826 * np.median(e) + 0.1
                w = v.copy()
                w[v] = e < 3.0 * mad + 0.5
            R[:, j] = B @ coef
            sd[j] = mad
        P = model + R
        dd = L - P
        cnt = have.sum(axis=1)
        med = (
            np.nanmedian(np.where(have[..., None], dd, np.nan), axis=1) if have.any() else dd[:, 0]
        )
        delta = np.where((cnt >= 3)[:, None], np.nan_to_num(med), 0.0)
    P = model + R + delta[:, None, :]
    g = np.clip(1.5 + 4.0 * sd, *gate)
    # labels far off the model (a tracklet that wandered onto another dot): withdrawn
    far = have & fit[None, :] & (np.linalg.norm(L - P, axis=-1) > reject * g[None, :])
    # ... but not in a frame the periodic model does not describe (the walker standing
    # before it sets off, a stylised step): where more than 2 and more than ``off_share``
    # of the labels lie off it, the model is wrong there, not the tracklets.  CMU 131_01
    # (start, walk, stop) at 45 deg, 30 fps: 0.43 -> 0.70 of the labels right, the
    # 72-view table of the steady walks the same row for row
    # (scripts/validate_video.py labels; docs/video_validation.md)
    n_off, n_lab = far.sum(axis=1), have.sum(axis=1)
    far &= (n_off <= np.maximum(2, off_share * n_lab))[:, None]
    for t in np.nonzero(far.any(axis=1))[0]:
        lab[t][np.isin(lab[t], np.nonzero(far[t])[0])] = -1
        have[t, far[t]] = False
    for t in range(n):
        free = np.nonzero(lab[t] < 0)[0]
        empty = np.nonzero(fit & ~have[t])[0]
        if not len(free) or not len(empty):
            continue
        d = np.linalg.norm(dets[t][free, None, :] - P[t, empty][None], axis=-1)
        big = 1e6
        c = np.where(d < g[empty][None, :], d, big)
        r, k = linear_sum_assignment(c)
        ok = c[r, k] < big
        lab[t][free[r[ok]]] = empty[k[ok]]
    return lab


def _complete(labels, dets, ids, lengths, model, scale, *, gate=0.6, min_len=3, evict=0.25):
    """Give unlabelled tracklets to joints left empty in their frames.

    A tracklet of at least ``min_len`` frames whose dots the template vote left out
    (real walkers are not Table 3's) goes to the joint that is free in its frames and
    nearest on median over them to the fitted template ``model`` (px), within ``gate``
    torso units; nearest pairs first.  So no joint stays empty (NaN) while an
    unexplained dot follows it.  "Free" allows short holders: tracklets under ``evict``
    times its length, together holding the joint in at most that share of its frames,
    give the joint up to a tracklet that spans 80 % of the video or more (they are
    scraps beside a dot followed throughout; CMU 35_01 at 45 deg, 120 Hz, depth
    occlusion: the near knee, tracked in all 358 frames, had been left out while a
    40-frame piece of the far knee held its label: legs NaN in 25 % of their seen
    frames, then none).  At half the video (tried), CMU 131_01 (stylised start-walk-stop,
    30 fps) lost: 0.533 -> 0.495 right at 30 deg, mirrored 0.024 -> 0.057 at 45;
    requiring the scraps to follow the joint's template path worse than the track
    (tried) undid the 35_01 repair (its fitted view, 57.5 deg for 45, puts the near
    knee's template path nearer the far knee).
    """
    n_frames = len(dets)
    present = presence(labels, ids, n_frames)
    holder = np.full((n_frames, 13), -1)
    for t, i in enumerate(ids):
        for k in i:
            j = labels.get(int(k))
            if j is not None:
                holder[t, j] = int(k)
    frames_of: dict[int, list] = {}
    for t, i in enumerate(ids):
        for m, k in enumerate(i):
            if int(k) not in labels and lengths[k] >= min_len:
                frames_of.setdefault(int(k), []).append((t, m))
    cand = []
    for k, fm in frames_of.items():
        tt = np.array([t for t, _ in fm])
        pts = np.array([dets[t][m] for t, m in fm])
        busy = present[tt]
        free = ~busy.any(axis=0)
        for j in np.nonzero(~free)[0]:
            held = holder[tt[busy[:, j]], j]
            short = all(lengths[h] < evict * len(tt) for h in np.unique(held) if h >= 0)
            free[j] = short and busy[:, j].mean() <= evict and len(tt) >= 0.8 * n_frames
        if not free.any():
            continue
        d = np.median(np.linalg.norm(pts[:, None, :] - model[tt], axis=-1), axis=0)  # (13,)
        for j in np.nonzero(free & (d < gate * scale))[0]:
            cand.append((float(d[j]), k, int(j), tt))
    out = dict(labels)
    for _, k, j, tt in sorted(cand, key=lambda c: c[0]):
        if k in out:
            continue
        held = {int(h) for h in holder[tt, j] if h >= 0}
        if any(h not in labels or lengths[h] >= evict * len(tt) for h in held):
            continue  # held by a tracklet completed here, or by a long one
        if held and present[tt, j].mean() > evict:
            continue
        for h in held:
            out.pop(h, None)
            present[holder[:, j] == h, j] = False
            holder[holder[:, j] == h, j] = -1
        out[k] = j
        present[tt, j] = True
        holder[tt, j] = k
    return out


def _tracklet_paths(dets, ids) -> dict:
    """``{tracklet id: (frames, (n, 2) positions px)}``."""
    acc: dict[int, tuple[list, list]] = {}
    for t, (d, i) in enumerate(zip(dets, ids, strict=True)):
        for m, k in enumerate(i):
            fr, xy = acc.setdefault(int(k), ([], []))
            fr.append(t)
            xy.append(d[m])
    return {k: (np.asarray(f), np.asarray(x, float).reshape(-1, 2)) for k, (f, x) in acc.items()}


def _end_velocity(f, x, at_end):
    """Velocity (px per frame) over a tracklet's last (``at_end``) or first 3 frames."""
    if len(f) < 2:
        return np.zeros(2)
    sl = slice(-3, None) if at_end else slice(0, 3)
    ff, xx = f[sl].astype(float), x[sl]
    return (xx[-1] - xx[0]) / max(ff[-1] - ff[0], 1.0)


def _bridge(paths, own, k, max_gap):
    """``(path, gap)``: where joint's other tracklets ``own`` break off before tracklet
    ``k`` and resume after it (each within ``max_gap`` frames), the cubic Hermite curve
    between those positions and velocities over ``k``'s frames, and the gap (frames);
    ``None`` unless both sides are there."""
    fr = paths[k][0]
    t0, t1 = int(fr[0]), int(fr[-1])
    before = after = None
    for o in own:
        f, x = paths[o]
        if f[-1] < t0 and t0 - f[-1] <= max_gap and (before is None or f[-1] > before[0]):
            before = (float(f[-1]), x[-1], _end_velocity(f, x, True))
        if f[0] > t1 and f[0] - t1 <= max_gap and (after is None or f[0] < after[0]):
            after = (float(f[0]), x[0], _end_velocity(f, x, False))
    if before is None or after is None:
        return None
    (ta, xa, va), (tb, xb, vb) = before, after
    h = tb - ta
    u = ((fr - ta) / h)[:, None]
    path = (
        (2 * u**3 - 3 * u**2 + 1) * xa
        + (u**3 - 2 * u**2 + u) * h * va
        + (-2 * u**3 + 3 * u**2) * xb
        + (u**3 - u**2) * h * vb
    )
    return path, h


def _bridge_var(paths, own, h, n, noise_px):
    """Mean squared error (px^2) of :func:`_bridge` over a gap of ``h`` frames for this
    joint: measured on its own tracklets ``own`` by cutting ``n`` frames out of each long
    enough one (up to 5 cuts each); where none is long enough, ``(a h^2 / 8)^2`` from
    its median acceleration ``a`` (px per frame^2).  At least ``noise_px^2``."""
    errs, accs = [], []
    h = int(round(h))
    for o in own:
        f, x = paths[o]
        if len(f) < 3 or np.any(np.diff(f) != 1):
            continue
        accs.append(np.linalg.norm(np.diff(x, 2, axis=0), axis=1))
        room = len(f) - (h + 1) - 4  # 2 frames each side for the velocities
        if room < 0:
            continue
        for s0 in np.unique(np.linspace(2, 2 + room, min(5, room + 1)).astype(int)):
            fake = {
                0: (f[s0 - 2 : s0], x[s0 - 2 : s0]),
                1: (f[s0 + h - 1 : s0 + h + 1], x[s0 + h - 1 : s0 + h + 1]),
            }
            fake[2] = (f[s0 : s0 + h - 1][: max(n, 1)], x[s0 : s0 + h - 1][: max(n, 1)])
            br = _bridge(fake, (0, 1), 2, h)
            if br is not None:
                errs.append(float(np.mean(np.sum((fake[2][1] - br[0]) ** 2, 1))))
    if errs:
        v = float(np.mean(errs))
    elif accs:
        v = (float(np.median(np.concatenate(accs))) * h * h / 8.0) ** 2
    else:
        return np.inf
    return max(v, noise_px**2)


def _continuity_swaps(
    labels,
    dets,
    ids,
    *,
    min_len=3,
    max_len=None,
    max_gap=8,
    chi2=16.0,
    noise_px=0.5,
    max_rounds=20,
):
    """Exchange the labels of two simultaneous tracklets where they continue each other's
    joint's track much better than their own.

    Where a wrist swings past a hip, the linker breaks both tracks and the template vote
    of the short pieces between the breaks can go either way (CMU 39_10 at 30 deg: the
    left wrist and the right hip exchanged in two pairs of 7-9 frames, labels 95.6 %
    right, Cm -0.049).  For a pair of labelled tracklets overlapping in at least half the
    shorter's frames, a joint whose track breaks off before the pair and resumes after it
    (within ``max_gap`` frames) predicts the path over each of the two (:func:`_bridge`),
    with the squared error that bridging a gap of that length has on the joint's own
    track (:func:`_bridge_var`: a hip's slow track predicts sharply, a wrist's loosely).
    Summed over the joints that can judge, as chi^2, the labels are exchanged when the
    exchange lowers it by more than ``chi2`` and to under half, and no frame would then
    hold a joint twice: a tracklet the exchange would clash with takes the other label
    where that clashes with nothing (a crossing's pieces may be 3 for 2 joints), else,
    a scrap of under a quarter of the shorter piece's frames, loses its label (at 120
    Hz a crossing leaves 1-6 frame scraps beside the pieces), else forbids the
    exchange; the best pair first, one per round, the evidence then read again.  A
    whole-video exchange has no neighbours to judge by and is left alone.  ``max_gap``
    (frames): :func:`label` passes 0.25 cycle, at least 8.

    ``max_len``: only pieces spanning at most this many frames are judged (default: any).
    A cubic bridge predicts a joint over a fraction of a gait cycle, and its misfit is
    one smooth error, not one per frame: over a whole cycle (CMU 08_02 at 30 deg, 120 Hz:
    two knee tracklets of 116-124 frames between crossings) the chi^2 of 124 frames
    exchanged two rightly voted knees.  :func:`label` passes 0.4 cycle."""
    paths = _tracklet_paths(dets, ids)
    out = dict(labels)

    def judged(k):
        f = paths[k][0]
        return len(f) >= min_len and (max_len is None or f[-1] - f[0] + 1 <= max_len)

    pairs = _simultaneous_pairs({k: paths[k][0] for k in out if judged(k)})
    gains: dict = {}  # pair -> its _exchange_gain, kept while its two joints' labels are
    changed: set | None = None  # joints whose tracklets changed in the last exchange
    var_cache: dict = {}  # (a joint's tracklets, gap, frames) -> _bridge_var
    for _ in range(max_rounds):  # one exchange per round, the evidence then re-read
        by_joint: dict[int, list] = {}
        for k, j in out.items():
            by_joint.setdefault(j, []).append(k)
        best = None
        for a, b in pairs:
            if a not in out or b not in out:  # a scrap unlabelled by an exchange
                continue
            # a pair's evidence is its two joints' tracklets: read again where they changed
            if changed is None or out[a] in changed or out[b] in changed or (a, b) not in gains:
                gains[a, b] = _exchange_gain(
                    paths, out, by_joint, a, b, max_gap, noise_px, var_cache
                )
            gain = gains[a, b]
            if gain is not None and gain[0] - gain[1] > chi2 and gain[1] < 0.5 * gain[0]:
                if best is None or gain[1] - gain[0] < best[0]:
                    best = (gain[1] - gain[0], a, b, gain[2], gain[3])
        if best is None:
            break
        _, a, b, follow, scraps = best
        changed = {out[a], out[b]}
        out[a], out[b] = out[b], out[a]
        out.update(follow)
        for o in scraps:
            del out[o]
    return out


def _share_frames(fp, fq) -> bool:
    """Do two tracklets' sorted frame arrays share a frame?  (Their spans first: cheap.)"""
    if fp[-1] < fq[0] or fq[-1] < fp[0]:
        return False
    return bool(np.intersect1d(fp, fq).size)


def _share(paths, p, q) -> bool:
    """Do tracklets ``p`` and ``q`` (of :func:`_tracklet_paths`) share a frame?"""
    return _share_frames(paths[p][0], paths[q][0])


def _simultaneous_pairs(frames: dict) -> list:
    """``(a, b)`` (``a < b``) of the tracklets ``{id: sorted frames}`` that share at least
    half the shorter's frames (the pairs :func:`_continuity_swaps` and
    :func:`_vote_exchanges` weigh); spans compared first."""
    ks = sorted(frames)
    out = []
    for ai, a in enumerate(ks):
        fa = frames[a]
        for b in ks[ai + 1 :]:
            fb = frames[b]
            if fa[-1] < fb[0] or fb[-1] < fa[0]:
                continue
            if np.intersect1d(fa, fb).size >= 0.5 * min(fa.size, fb.size):
                out.append((a, b))
    return out


def _exchange_gain(paths, labels, by_joint, a, b, max_gap, noise_px, var_cache=None):
    """``(chi2 kept, chi2 exchanged, follow, scraps)`` of tracklets ``a`` and ``b``'s
    labels, from the joints' tracks on both sides (:func:`_continuity_swaps`;
    ``by_joint``: joint -> its tracklets; ``follow``: ``{tracklet: label}`` of those
    that take the other label with the exchange, ``scraps``: short ones that lose
    theirs); ``None`` where no joint can judge, the labels are alike, or the exchange
    would put a joint twice in a frame beside a longer tracklet."""
    ja, jb = labels[a], labels[b]
    if ja == jb:
        return None
    var_cache = {} if var_cache is None else var_cache
    fa, fb = paths[a][0], paths[b][0]
    own = {ja: [o for o in by_joint[ja] if o != a], jb: [o for o in by_joint[jb] if o != b]}
    # a tracklet that would then share a frame with its joint's new piece follows the
    # exchange (takes the other label) where that clashes with nothing (the crossing's
    # first piece of a pair: 3 tracklets for 2 joints); else a scrap of a few frames
    # (under a quarter of the shorter piece) loses its label; anything longer forbids it
    minor = 0.25 * min(fa.size, fb.size)
    follow, scraps = {}, []
    for j, new, piece in ((jb, ja, a), (ja, jb, b)):
        for o in own[j]:
            if not _share(paths, o, piece):
                continue
            fo = paths[o][0]
            holders = [q for q in own[new] if q not in follow] + [a if new == jb else b]
            if not any(_share(paths, q, o) for q in holders if q != o):
                follow[o] = new
            elif fo.size < minor:
                scraps.append(o)
            else:
                return None
    clash = set(follow) | set(scraps)
    own = {j: [o for o in v if o not in clash] for j, v in own.items()}
    keep = swap = 0.0
    judged = False
    for j, mine, other in ((ja, a, b), (jb, b, a)):
        pm = _bridge(paths, own[j], mine, max_gap)
        po = _bridge(paths, own[j], other, max_gap)
        if pm is None or po is None:
            continue
        for (path, h), k, kept in ((pm, mine, True), (po, other, False)):
            x = paths[k][1]
            key = (tuple(own[j]), h, len(x))
            if key not in var_cache:
                var_cache[key] = _bridge_var(paths, own[j], h, len(x), noise_px)
            c = float(np.sum((x - path) ** 2)) / var_cache[key]
            keep, swap = (keep + c, swap) if kept else (keep, swap + c)
        judged = True
    if not (judged and np.isfinite(keep) and np.isfinite(swap)):
        return None
    return keep, swap, follow, scraps


def _assign(votes, lengths, ids, n_frames):
    """Tracklet -> joint, greedy by votes; tracklets sharing a joint never overlap."""
    nid = len(lengths)
    span = np.zeros((nid, 2), int)
    span[:, 0] = n_frames
    span[:, 1] = -1
    for t, i in enumerate(ids):
        if len(i):
            span[i, 0] = np.minimum(span[i, 0], t)
            span[i, 1] = np.maximum(span[i, 1], t)
    occ = np.zeros((n_frames, 13), bool)
    tt = np.concatenate([np.full(len(i), t) for t, i in enumerate(ids)] + [np.zeros(0, int)])
    kk = np.concatenate(list(ids) + [np.zeros(0, int)]).astype(int)
    order_k = np.argsort(kk, kind="stable")
    bounds = np.searchsorted(kk[order_k], np.arange(nid + 1))
    frames_of = [tt[order_k[bounds[k] : bounds[k + 1]]] for k in range(nid)]
    labels = {}
    cand = np.argwhere(votes >= np.maximum(2.0, 0.5 * lengths[:, None]))
    order = np.argsort(-votes[cand[:, 0], cand[:, 1]], kind="stable")
    for k, j in cand[order]:
        if k in labels or lengths[k] < 2 or (lengths[k] == 2 and votes[k, j] < 2):
            continue
        fr = frames_of[k]
        if occ[fr, j].any():
            continue
        occ[fr, j] = True
        labels[int(k)] = int(j)
    return labels, _vote_share(votes, labels, lengths)


def _vote_exchanges(labels, votes, ids, *, max_rounds=50):
    """Exchange the labels of two simultaneous tracklets where that gives the two more
    template votes in all.

    :func:`_assign` is greedy: the tracklet with the most votes for a joint takes it,
    and a rival that voted less for it goes elsewhere (:func:`_complete`), although
    the pair may hold more votes the other way round.  CMU 35_01 at 45 deg (depth
    occlusion, 30 fps): the right wrist (90 frames, 39 votes wrist / 51 hip) took the
    hip, the hip (88 frames, 35 hip / 21 wrist) was left the wrist: 72 votes against
    74 for the right labels.  Pairs overlapping in at least half the shorter's frames
    are exchanged, the largest gain first, where no frame would then hold a joint
    twice; until no exchange gains."""
    out = dict(labels)
    frames = {}
    for t, i in enumerate(ids):
        for k in i:
            k = int(k)
            if k in out:
                frames.setdefault(k, []).append(t)
    fr = {k: np.asarray(v) for k, v in frames.items()}
    pairs = _simultaneous_pairs(fr)
    for _ in range(max_rounds):
        by_joint: dict[int, list] = {}
        for k, j in out.items():
            by_joint.setdefault(j, []).append(k)
        best = None
        for a, b in pairs:
            ja, jb = out[a], out[b]
            if ja == jb:
                continue
            gain = votes[a, jb] + votes[b, ja] - votes[a, ja] - votes[b, jb]
            if gain <= 0 or (best is not None and gain <= best[0]):
                continue
            clash = any(_share_frames(fr[o], fr[a]) for o in by_joint[jb] if o != b) or any(
                _share_frames(fr[o], fr[b]) for o in by_joint[ja] if o != a
            )
            if not clash:
                best = (gain, a, b)
        if best is None:
            break
        _, a, b = best
        out[a], out[b] = out[b], out[a]
    return out


def _motion_exchanges(labels, votes, dets, ids, model, *, tie=0.2, clear=0.5, min_len=10):
    """Exchange two joints' labels, every tracklet of each, where the template votes
    barely tell them apart and their motion does.

    A wrist hanging beside a hip collects votes for both; CMU 35_01 at 45 deg (120 Hz,
    depth occlusion): the right wrist 157 wrist / 196 hip votes, the right hip 79 / 98,
    so the longer wrist took the hip.  Their paths do differ: the wrist swings with the
    arm, the hip barely moves.  For two joints (not left/right mirrors: the sides are
    decided apart, :func:`~.sides.decide_left_right`) whose exchange changes their
    tracklets' votes by under ``tie`` of the kept, each tracklet's path (``min_len``
    frames or more), its mean removed, is compared with the fitted template's
    (``model``, px) path of each joint over the same frames, its mean removed (the
    template's proportions do not enter); the labels are exchanged where that misfits
    under ``clear`` times the kept."""
    out = dict(labels)
    paths = _tracklet_paths(dets, ids)
    by_joint: dict[int, list] = {}
    for k, j in out.items():
        by_joint.setdefault(j, []).append(k)

    def misfit(ks, j):
        e = 0.0
        for k in ks:
            f, x = paths[k]
            if f.size >= min_len:
                m = model[f, j]
                e += float(np.sum(((x - x.mean(0)) - (m - m.mean(0))) ** 2))
        return e

    js = sorted(by_joint)
    for ai, ja in enumerate(js):
        for jb in js[ai + 1 :]:
            if MIRROR[ja] == jb:
                continue
            A, B = by_joint[ja], by_joint[jb]
            kept = sum(votes[k, ja] for k in A) + sum(votes[k, jb] for k in B)
            other = sum(votes[k, jb] for k in A) + sum(votes[k, ja] for k in B)
            if abs(other - kept) > tie * max(kept, 1):
                continue
            keep = misfit(A, ja) + misfit(B, jb)
            swap = misfit(A, jb) + misfit(B, ja)
            if swap < clear * keep:
                for k in A:
                    out[k] = jb
                for k in B:
                    out[k] = ja
                by_joint[ja], by_joint[jb] = B, A
    return out


def _mirror_joins(labels, dets, ids, *, max_gap=2, ratio=0.4, max_px=6.0):
    """Give a piece the mirror joint's label where it plainly runs on into that joint's
    track and that joint is free in its frames.

    A piece labelled ``X`` whose end (or start), carried on at its last 3 frames'
    velocity, lands on the first (last) dot of a ``mirror(X)`` track that begins
    within ``max_gap`` frames after it (ends before it) -- within ``max_px`` and under
    ``ratio`` times the distance to the nearest ``X`` track begun (ended) there -- is
    that joint's: its label becomes ``mirror(X)`` where no ``mirror(X)`` tracklet
    shares its frames and it is no longer than the track it joins.  CMU 35_01 at 30
    deg, 30 fps, depth occlusion: the right wrist's first 11 frames (its track broke
    where the dot passed the hip) carried the left wrist's label while the left wrist
    was hidden."""
    out = dict(labels)
    paths = {k: v for k, v in _tracklet_paths(dets, ids).items() if k in out}
    first: dict[int, list] = {}  # frame -> tracklets starting (ending) there
    last: dict[int, list] = {}
    for o, (fo, _) in paths.items():
        first.setdefault(int(fo[0]), []).append(o)
        last.setdefault(int(fo[-1]), []).append(o)
    for k in sorted(paths, key=lambda k: len(paths[k][0])):
        f, x = paths[k]
        j = out[k]
        m = int(MIRROR[j])
        if m == j:
            continue
        for at_end in (True, False):
            t0 = int(f[-1] if at_end else f[0])
            p0 = (x[-1] if at_end else x[0]) + (1 if at_end else -1) * _end_velocity(f, x, at_end)
            best = {}
            near = (first if at_end else last).get
            for gap in range(1, max_gap + 1):
                for o in near(t0 + gap if at_end else t0 - gap, ()):
                    if out[o] not in (j, m):
                        continue
                    xo = paths[o][1]
                    d = float(np.linalg.norm((xo[0] if at_end else xo[-1]) - p0))
                    role = "same" if out[o] == j else "mirror"
                    if role not in best or d < best[role][0]:
                        best[role] = (d, o)
            if "mirror" not in best:
                continue
            d_m, o = best["mirror"]
            d_s = best["same"][0] if "same" in best else np.inf
            if not (d_m <= max_px and d_m < ratio * d_s and len(f) <= len(paths[o][0])):
                continue
            if any(out[q] == m and _share_frames(paths[q][0], f) for q in paths if q != k):
                continue
            out[k] = m
            break
    return out


#: a labelled wrist moving under this fraction of its same-side hip's motion about the
#: head has its label exchanged with the hip's (:func:`_wrist_hip_check`)
WRIST_HIP_RATIO = 0.8


def _wrist_hip_check(labels, dets, ids, *, min_frames=20):
    """Exchange a side's wrist and hip labels (every tracklet of each) where the
    labelled wrist moves less about the head than the labelled hip.

    The arm swings, the pelvis does not: about the head, the image motion (RMS over
    frames, both axes) of the wrist is 1.45-4.6 times the same-side hip's in every CMU
    walk and thesis walker projected at 0-135 deg (35_01, whose arms swing least, at
    60 deg: 1.45).  The votes can be wrong the other way: the sweep's 45 deg video of
    CMU 35_01 with depth occlusion had its right wrist and hip exchanged (wrist 19 / hip
    50 votes for the wrist's track), the wrist's label then moving 0.53 times the
    hip's; Cm read 0.459 +- 0.009 for 0.672.  Exchanged below :data:`WRIST_HIP_RATIO`,
    over ``min_frames`` frames where the head, the wrist and the hip are all seen."""
    pos = _joint_positions(labels, dets, ids)
    out = dict(labels)
    head = JOINTS.index("head")
    for side in ("r_", "l_"):
        w, h = JOINTS.index(side + "wrist"), JOINTS.index(side + "hip")
        ok = np.isfinite(pos[:, [head, w, h], 0]).all(axis=1)
        if ok.sum() < min_frames:
            continue
        if _spread(pos[ok, w] - pos[ok, head]) < WRIST_HIP_RATIO * _spread(
            pos[ok, h] - pos[ok, head]
        ):
            for k, j in labels.items():
                if j == w:
                    out[k] = h
                elif j == h:
                    out[k] = w
    return out


def _joint_positions(labels, dets, ids) -> np.ndarray:
    """``(frames, 13, 2)`` px: each joint's labelled dot per frame (NaN: none)."""
    pos = np.full((len(ids), 13, 2), np.nan)
    lut = label_lut(labels, ids)
    for t, i in enumerate(ids):
        if len(i):
            j = lut[i]
            ok = j >= 0
            pos[t, j[ok]] = dets[t][ok]
    return pos


def _spread(rel) -> float:
    """RMS distance (px) of points ``(n, 2)`` from their mean: a dot's image motion."""
    return float(np.sqrt(np.sum(np.var(rel, axis=0))))


#: a hip tracklet moving about the head more than this times the other hip's track
#: is not a hip (:func:`_hip_pieces`)
HIP_HIP_RATIO = 2.2


def _hip_pieces(labels, dets, ids, *, min_frames=10, ref_frames=20):
    """Relabel hip tracklets that move like a wrist.

    The two hips move alike about the head: 1.0-1.76 times each other in every CMU walk
    and thesis walker at 0-135 deg, while a wrist moves 1.45 times the larger or more.
    A tracklet labelled as one hip (``min_frames`` frames or more with the head seen)
    that moves over :data:`HIP_HIP_RATIO` times the other hip's whole track (``ref_frames``
    or more) is a wrist piece: it takes its side's wrist label where that wrist is free
    in its frames, else loses its label.  The sweep's 45 deg video of CMU 35_01 with
    depth occlusion, whose far hip is never in view: the far wrist's first 36 frames had
    the far hip's label (3.1 times the near hip's motion), and Cm read 0.515 +- 0.011
    for 0.672."""
    paths = _tracklet_paths(dets, ids)
    head = _joint_positions(labels, dets, ids)[:, JOINTS.index("head")]

    def about_head(ks):
        rel = [x - head[f] for k in ks for f, x in (paths[k],)]
        rel = np.concatenate(rel) if rel else np.zeros((0, 2))
        return rel[np.isfinite(rel[:, 0])]

    out = dict(labels)
    for side, other in (("r_", "l_"), ("l_", "r_")):
        h, ho, w = (
            JOINTS.index(x + y) for x, y in ((side, "hip"), (other, "hip"), (side, "wrist"))
        )
        ref = about_head([k for k, j in labels.items() if j == ho])
        if len(ref) < ref_frames:
            continue
        m_ref = _spread(ref)
        busy_w = {int(t) for k, j in out.items() if j == w for t in paths[k][0]}
        for k in [k for k, j in labels.items() if j == h]:
            rel = about_head([k])
            if len(rel) >= min_frames and _spread(rel) > HIP_HIP_RATIO * m_ref:
                frames_k = {int(t) for t in paths[k][0]}
                if frames_k & busy_w:
                    del out[k]
                else:
                    out[k] = w
                    busy_w |= frames_k
    return out


def _vote_share(votes, labels, lengths) -> np.ndarray:
    """``(13,)`` per joint: the share of its labelled frames whose dot the template vote
    also gave it (0 for a joint never labelled)."""
    good, tot = np.zeros(13), np.zeros(13)
    for k, j in labels.items():
        good[j] += votes[k, j]
        tot[j] += lengths[k]
    return np.where(tot > 0, good / np.maximum(tot, 1), 0.0)


def label_detections(dets, ids, alts, lab: Labelling) -> list[np.ndarray]:
    """Joint index of every detection of every frame (-1: unlabelled).

    The tracklet labels of ``lab``; where one dot was found but two mirror joints were
    predicted there (``alts``: :attr:`gaitfit.video.link.Linker.alt` of each frame), the
    dot goes to the joint nearer the camera side; then stray detections are labelled
    against the periodic model (:func:`_fill`).
    """
    n = len(dets)
    c = np.cos(np.deg2rad(lab.azimuth))
    far = "l_" if c > 0.3 else ("r_" if c < -0.3 else None)
    nid = int(max((i.max() for i in ids if len(i)), default=-1)) + 1
    lut = np.full(nid + 1, -1)  # tracklet id -> joint (-1: none; index nid: no alt)
    for k, j in lab.labels.items():
        lut[k] = j
    per_det = []
    for t in range(n):
        j = lut[ids[t]] if len(ids[t]) else np.zeros(0, int)
        if far and len(j):
            ja = lut[np.where(alts[t] >= 0, alts[t], nid)]
            # one dot where two were predicted: the far one is the hidden one
            far_j = np.array([JOINTS[x].startswith(far) if x >= 0 else False for x in ja])
            flip = (j >= 0) & (ja >= 0) & (ja == MIRROR[np.maximum(j, 0)]) & far_j
            j = np.where(flip, ja, j)
        per_det.append(j.copy())
    return _fill(dets, per_det, lab.model, lab.phase)
