"""What a single 2D view can say about the yaws: constant line yaw offsets (issue 14).

For each real CMU walk in ``../shared/data/external/cmu-mocap`` this prints

- the *constant* yaw of the shoulder line and of the hip line relative to the local
  heading (deg; :func:`gaitfit.direct.direct_series`, the mean over the recording),
  which Table 2 takes to be 0 (the lines square to the walking direction);
- the model-free 3D yaw amplitudes and torsion ratio (:func:`gaitfit.direct.
  direct_indices`);
- the same amplitudes read off an exact orthographic projection at each azimuth with
  no model at all: the right-minus-left image x extent ``dx(t)`` of each line, its
  first harmonic at the gait period over its mean, times ``tan(azimuth)``
  (``dx = w (cos psi sin a + sin psi cos a)`` for a line of width ``w`` at yaw ``psi``
  seen at azimuth ``a``: the first harmonic of ``psi`` over the mean is
  ``psi_1 / tan a`` when ``psi`` has no constant part).

A constant offset ``psi_0`` makes that read ``psi_1 tan a / tan(a + psi_0)`` (about
``psi_1 (1 - 2 psi_0)`` at 45 deg, ``psi_0`` in rad) and the line's mean image width
``w sin(a + psi_0) / sin a`` (about ``w (1 + psi_0)``).  From one view the offset cannot
be told from the width, so a walker whose hip line sits 7 deg off square (08_02) gives
any 2D method a hip yaw ~25 % low and a hip width ~13 % high, at every oblique view.

    PYTHONPATH=$PWD python scripts/line_offsets.py [--azimuths 30 45 60]

``docs/video_validation.md`` holds the table.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

PAIRS = (("r_shoulder", "l_shoulder"), ("r_hip", "l_hip"))


def _first_harmonic(t, y, period_s):
    """Mean and first-harmonic amplitude of ``y`` (trend and 2nd harmonic fitted too)."""
    w = 2 * np.pi * t / period_s
    X = np.stack(
        [np.ones_like(t), t - t.mean(), np.cos(w), np.sin(w), np.cos(2 * w), np.sin(2 * w)], 1
    )
    ok = np.isfinite(y)
    b = np.linalg.lstsq(X[ok], y[ok], rcond=None)[0]
    return float(b[0]), float(np.hypot(b[2], b[3]))


def image_yaws(traj3d, azimuth_deg: float, period_s: float) -> tuple[float, float]:
    """Shoulder and hip yaw amplitudes (deg) read off the exact projection at
    ``azimuth_deg`` by the line-extent ratio (module docstring), no model."""
    from gaitfit.core.trajectory import JOINT_INDEX
    from gaitfit.model.camera import Camera
    from gaitfit.video.render import render_truth

    truth = render_truth(traj3d, Camera(azimuth_deg=azimuth_deg, image_size=(640, 480)))
    p, t = np.asarray(truth.positions, float), np.asarray(traj3d.times, float)
    out = []
    for a, b in PAIRS:
        dx = p[:, JOINT_INDEX[a], 0] - p[:, JOINT_INDEX[b], 0]
        mean, amp = _first_harmonic(t, dx, period_s)
        out.append(float(np.degrees(amp / abs(mean) * np.tan(np.radians(azimuth_deg)))))
    return out[0], out[1]


def main(argv=None) -> None:
    from make_population_prior import WALKS, data_dir

    from gaitfit.direct import direct_indices, direct_series
    from gaitfit.io import read_trajectory

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--azimuths", nargs="+", type=float, default=[30.0, 45.0, 60.0])
    a = ap.parse_args(argv)
    d = data_dir()
    head = "| walk | const. yaw shoulder / hip (deg) | 3D shoulder / hip yaw, torsion |"
    head += "".join(f" image {az:g} deg: shoulder / hip yaw, torsion |" for az in a.azimuths)
    print(head)
    print("|" + "---|" * (3 + len(a.azimuths)))
    for name in WALKS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t3 = read_trajectory(d / name).canonical()
        ref = direct_indices(t3)
        T = float(ref["period_s"]["value"])
        ser = direct_series(t3, period_s=T)
        c_s, c_h = np.nanmean(ser["shoulder"][:, 1]), np.nanmean(ser["hip"][:, 1])
        sy = ref["shoulder_rotation_deg"]["y"]["value"]
        hy = ref["hip_rotation_deg"]["y"]["value"]
        row = f"| {Path(name).stem} | {c_s:+.1f} / {c_h:+.1f} | {sy:.2f} / {hy:.2f}, "
        row += f"{ref['torsion_ratio']['value']:.3f} |"
        for az in a.azimuths:
            s2, h2 = image_yaws(t3, az, T)
            row += f" {s2:.2f} / {h2:.2f}, {s2 / h2:.3f} |"
        print(row, flush=True)


if __name__ == "__main__":
    main()
