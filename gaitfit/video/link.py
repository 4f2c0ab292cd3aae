"""Linking: per-frame detections into tracklets (identities over frames).

Constant-velocity prediction and ``scipy.optimize.linear_sum_assignment`` frame to
frame, bridging gaps of a few frames; a tracklet is ended rather than risk a swap when
its match is ambiguous.  Distances in pixels, times in frames.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["Linker", "link"]


class Linker:
    """Online frame-to-frame linker (constant-velocity prediction, gated assignment).

    A track is ended rather than risk an identity swap when its assignment is ambiguous
    (another dot nearly as close); tracks bridge up to ``max_gap`` missing frames.
    Distances in px.  After :meth:`step`, ``alt`` holds, per detection of that frame, the
    id of another live track that found no dot but predicted this one (-1: none), so
    that labelling can give the dot to the nearer-side joint.
    """

    def __init__(
        self,
        *,
        max_gap: int = 4,
        gate: float = 6.0,
        gate_new: float = 20.0,
        ambiguity: float = 1.5,
    ):
        self.max_gap, self.gate, self.gate_new = int(max_gap), float(gate), float(gate_new)
        self.ambiguity = float(ambiguity)
        self.pos = np.zeros((0, 2))
        self.vel = np.zeros((0, 2))
        self.last = np.zeros(0, int)
        self.nseen = np.zeros(0, int)
        self.ids = np.zeros(0, int)
        self.next_id = 0
        self.alt = np.zeros(0, int)

    def step(self, t: int, dets: np.ndarray) -> np.ndarray:
        """Assign track ids to the detections of frame ``t``."""
        alive = (t - self.last) <= self.max_gap + 1
        self.pos, self.vel = self.pos[alive], self.vel[alive]
        self.last, self.nseen, self.ids = self.last[alive], self.nseen[alive], self.ids[alive]
        n, m = len(dets), len(self.pos)
        out = np.full(n, -1, int)
        self.alt = np.full(n, -1, int)
        if n and m:
            gap = (t - self.last).astype(float)
            pred = self.pos + self.vel * gap[:, None]
            cost = np.linalg.norm(pred[:, None, :] - dets[None, :, :], axis=-1)  # (m, n)
            speed = np.linalg.norm(self.vel, axis=1)
            g = np.where(
                self.nseen >= 2, self.gate + 0.3 * speed * gap + 2.0 * (gap - 1), self.gate_new
            )
            big = 1e6
            c = np.where(cost < g[:, None], cost, big)
            r, k = linear_sum_assignment(c)
            ok = c[r, k] < big
            r, k = r[ok], k[ok]
            matched = np.zeros(m, bool)
            matched[r] = True
            # ambiguous (another dot or track nearly as close): end the track rather
            # than risk a swap; the dot starts a new tracklet
            c1 = cost[r, k]
            cx = cost.copy()
            cx[r, k] = np.inf
            c2 = np.minimum(cx[r].min(axis=1, initial=np.inf), cx[:, k].min(axis=0, initial=np.inf))
            amb = c2 < c1 + self.ambiguity
            self.last[r[amb]] = -(10**9)
            r, k, c1 = r[~amb], k[~amb], c1[~amb]
            out[k] = self.ids[r]
            # another live track that found no dot but predicted this one: recorded, so
            # that labelling can give the dot to the nearer-side joint
            if (~matched).any() and len(k):
                cu = np.where(~matched[:, None], cost[:, k], np.inf)  # (m, len(k))
                cu = np.where(cu < c1[None, :] + 4.0, cu, np.inf)
                best = np.argmin(cu, axis=0)
                has = np.isfinite(cu[best, np.arange(len(k))])
                self.alt[k[has]] = self.ids[best[has]]
            g1 = gap[r][:, None]
            newv = (dets[k] - self.pos[r]) / g1
            young = (self.nseen[r] < 2)[:, None]
            self.vel[r] = np.where(young, newv, 0.7 * newv + 0.3 * self.vel[r])
            self.pos[r] = dets[k]
            self.last[r] = t
            self.nseen[r] += 1
        new = out < 0
        k = int(new.sum())
        if k:
            ids = np.arange(self.next_id, self.next_id + k)
            self.next_id += k
            out[new] = ids
            self.pos = np.concatenate([self.pos, dets[new]])
            self.vel = np.concatenate([self.vel, np.zeros((k, 2))])
            self.last = np.concatenate([self.last, np.full(k, t)])
            self.nseen = np.concatenate([self.nseen, np.ones(k, int)])
            self.ids = np.concatenate([self.ids, ids])
        return out


def link(detections: Iterable[np.ndarray], **kwargs) -> list[np.ndarray]:
    """Link per-frame detections (each ``(n, 2)`` px) into tracklets.

    Returns one integer array per frame: the tracklet id of each detection.  Keywords:
    ``max_gap`` (frames bridged), ``gate`` and ``gate_new`` (px).
    """
    lk = Linker(**kwargs)
    return [lk.step(t, np.asarray(d, float).reshape(-1, 2)) for t, d in enumerate(detections)]
