"""The printed Appendix A program's integer tables and per-frame bookkeeping (literal mode).

Helpers of :mod:`gaitfit.model.cutting` for ``literal=True``: what the C program computes
on its 9-degree frames with C integer arithmetic, kept apart from the continuous model.
``tests/model/data/appendix_a.c`` (the printed program, compiled in the tests) is the
reference they are checked against.
"""

from __future__ import annotations

import functools
import math

import jax.numpy as jnp
import numpy as np

__all__ = [
    "RAD_PRINTED",
    "FRAME_STEP",
    "printed_ankle_table",
    "printed_fall_counts",
    "literal_body_x",
]

#: ``#define RAD 0.017453`` (truncated; the repaired model uses pi / 180).
RAD_PRINTED = 0.017453
#: ``for (i = 0; i < 360; i += 9)``.
FRAME_STEP = 9


@functools.lru_cache(maxsize=16)
def printed_ankle_table(delay: int) -> np.ndarray:
    """``SIA[]`` exactly as ``ankl_tbl``, ``ankl_sym`` and ``ankl_end`` fill it.

    Integer arithmetic as in C; 541 entries because ``ankl_tbl`` writes ``SIA[540]``.
    """
    sia = np.zeros(541)
    # ankl_tbl
    for i in range(181):
        sia[i] = 0.0
        sia[i + 360] = 0.0
    # ankl_sym(N = 360 + DELAY, DELAY)
    nn, pause = 360 + delay, delay
    big_i = 0
    for j in range(270, nn + 1):
        z = big_i
        a = (2 * z - (2 * pause * z) // (90 + pause)) * RAD_PRINTED
        a = (math.cos(a) + 1) / 2
        sia[j] = a
        sia[j - 2 * big_i] = a
        big_i += 1
    for big_i in range(360, nn + 1):
        sia[big_i - 360] = sia[big_i]
    # ankl_end(N = 180 - DELAY)
    for i in range(180 - delay, 181):
        sia[i + 360] = sia[i]
    return sia


def printed_fall_counts(delay: int):
    """Per 9-degree frame, how many of the two FALFO ``if``s fire (0, 1 or 2)."""
    frames = np.arange(0, 360, FRAME_STEP)
    cnt = ((frames >= 180 - delay) & (frames <= 180 + delay)).astype(float)
    cnt += ((frames >= 360 - delay) | (frames <= delay)).astype(float)
    return frames, cnt


def literal_body_x(theta, stride, delay: int, xinit):
    """Mid-hip x of the printed loop: per-frame ``FALFO`` increments, ``(int)``-truncated
    ``XINIT`` updates at ``i = 180`` and after ``i = 351``, ``COSI`` from the sine table.

    ``theta``: phase in degrees (on the 9-degree grid); ``stride``: ``STEP`` (px).
    """
    n_cycle = jnp.floor(theta / 360.0)
    u = theta - 360.0 * n_cycle
    frames, cnt = printed_fall_counts(delay)
    first = frames <= 180
    in_first = u <= 180.0
    mask = (frames <= u[..., None]) & (first == in_first[..., None])
    falfo = 0.02 * stride * jnp.sum(jnp.where(mask, cnt, 0.0), axis=-1)
    f1 = 0.02 * stride * cnt[first].sum()
    f2 = 0.02 * stride * cnt[~first].sum()
    adv1 = jnp.floor(stride + f1)
    adv2 = jnp.floor(stride + f2)
    x_init = xinit + n_cycle * (adv1 + adv2) + jnp.where(in_first, 0.0, adv1)
    cosi = jnp.where(in_first, jnp.sin((u + 90.0) * RAD_PRINTED), jnp.sin((u - 90.0) * RAD_PRINTED))
    return x_init - cosi * stride / 2 + falfo
