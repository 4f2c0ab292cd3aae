"""The product's main job: inputs (videos or trajectory files) -> fitted indices (result JSON).

``analyze_path`` fits one input and returns the result JSON of DESIGN.md; bad input raises
:class:`~gaitfit.errors.GaitfitError`.  ``analyze_inputs`` runs many inputs as one batch
(they share compiled solvers) and isolates failures as ``{"input": ..., "error": ...}``.
``roundtrip`` closes the loop synthesize -> (render -> track) -> fit against the truth.
"""

from __future__ import annotations

import math
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import GaitfitError, GaitfitWarning
from ..fitting import FitOptions, fit
from ..results import CM_WIDTHS_WORDS, format_entry, result_json

__all__ = [
    "VIDEO_SUFFIXES",
    "load_input",
    "load_for_fit",
    "fit_input",
    "input_result",
    "direct_block",
    "analyze_trajectory",
    "analyze_path",
    "analyze_inputs",
    "format_table",
    "roundtrip",
    "format_roundtrip",
]

VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm"})


def load_input(path, *, asf=None, mapping=None) -> Trajectory:
    """Read a trajectory file, or track a video into 2D image-coordinate joints.

    ``mapping`` (``--map FILE.json``): the marker mapping of a .c3d/.trc file, a JSON
    object joint -> marker name or list of names to average."""
    path = Path(path)
    if not path.exists():
        raise GaitfitError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if mapping is not None and suffix not in (".c3d", ".trc"):
        raise GaitfitError(f"{path}: --map applies to marker files (.c3d, .trc)")
    if suffix in VIDEO_SUFFIXES:
        from ..video.track import track_video

        return track_video(path)
    from .. import io

    kwargs = {"asf": asf} if (asf is not None and suffix == ".amc") else {}
    if mapping is not None:
        kwargs["mapping"] = str(mapping)
    return io.read_trajectory(path, **kwargs)


def _check_view(traj: Trajectory, azimuth_deg, elevation_deg) -> None:
    if traj.dim == 3 and (azimuth_deg is not None or elevation_deg is not None):
        raise GaitfitError(
            "--azimuth/--elevation describe the camera of a video or 2D image "
            "trajectory; a 3D recording has no camera: leave them out"
        )


def analyze_trajectory(
    traj: Trajectory,
    *,
    input_name: str | None = None,
    period_s: float | None = None,
    joints=None,
    options: FitOptions | None = None,
    azimuth_hint: float | None = None,
    azimuth_deg: float | None = None,
    elevation_deg: float | None = None,
) -> dict:
    """Fit one trajectory and return its result JSON (:func:`gaitfit.results.result_json`,
    with ``warnings``).  ``azimuth_deg`` / ``elevation_deg``: a known camera (2D only,
    :func:`gaitfit.fitting.fit`)."""
    _check_view(traj, azimuth_deg, elevation_deg)
    res = fit(
        traj,
        joints=joints,
        period_s=period_s,
        options=options,
        azimuth_hint=azimuth_hint,
        azimuth_deg=azimuth_deg,
        elevation_deg=elevation_deg,
    )
    return result_json(res, input_name)


def load_for_fit(path, *, asf=None, facing=None, mapping=None) -> tuple[Trajectory, float | None]:
    """``(trajectory, azimuth hint)`` of an input: a video is tracked
    (:func:`gaitfit.video.track.track_video_result`, ``facing`` ``"toward"``/``"away"``
    the camera if known) and its tracker's viewing azimuth is the hint; a trajectory
    file has none.  The one loader of ``analyze``, ``report``, ``roundtrip`` and
    ``batch``."""
    path = Path(path)
    if path.suffix.lower() in VIDEO_SUFFIXES and path.exists():
        from ..video.track import track_video_result

        tres = track_video_result(path, facing=facing)
        return tres.trajectory, float(tres.azimuth_deg)
    return load_input(path, asf=asf, mapping=mapping), None


def fit_input(
    path,
    *,
    period_s=None,
    joints=None,
    asf=None,
    options=None,
    azimuth_deg=None,
    elevation_deg=None,
    facing=None,
    mapping=None,
):
    """Load (or track) and fit one input: ``(trajectory, FitResult)``; the one code path
    behind :func:`analyze_path` and :func:`gaitfit.app.report.write_report`, so they give
    identical numbers.  ``facing``: a video's walker faces ``"toward"``/``"away"`` the
    camera (the tracker's left/right; default: from occlusions).  Raises
    :class:`GaitfitError` on bad input."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GaitfitWarning)
        traj, hint = load_for_fit(path, asf=asf, facing=facing, mapping=mapping)
    said = [" ".join(str(w.message).split()) for w in caught if w.category is GaitfitWarning]
    for w in caught:  # anything else goes on as it came
        if w.category is not GaitfitWarning:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    _check_view(traj, azimuth_deg, elevation_deg)
    res = fit(
        traj,
        joints=joints,
        period_s=period_s,
        options=options,
        azimuth_hint=hint,
        azimuth_deg=azimuth_deg,
        elevation_deg=elevation_deg,
    )
    res.extra["reader_warnings"] = said  # the reader's own warnings (virtual joints, ...)
    return traj, res


#: the indices that the fit and the direct estimate are compared on (2 combined stderrs)
_AGREE = (
    ("cm", ("cm",)),
    ("torsion ratio", ("torsion_ratio",)),
    ("shoulder yaw", ("shoulder_rotation_deg", "y")),
    ("hip yaw", ("hip_rotation_deg", "y")),
)


def _entry(d, keys):
    for k in keys:
        d = d.get(k) if isinstance(d, dict) else None
    return d if isinstance(d, dict) else None


def direct_block(traj: Trajectory, res, *, n_boot: int = 100) -> tuple[dict | None, list[str]]:
    """The model-free estimate of a 3D input (:func:`gaitfit.direct.direct_indices`) on
    the frames the fit kept, and the warnings where it and the fit disagree by more than
    two combined standard errors.  The direct estimate reads the data alone (its own
    period; the fit's only where it finds none), so agreement is shown, not built in."""
    from ..direct import direct_indices

    i0, i1 = res.extra.get("window") or (0, traj.n_frames)
    part = traj.slice(int(i0), int(i1))
    said = []
    try:
        d = direct_indices(part, n_boot=n_boot)
    except GaitfitError:
        try:
            d = direct_indices(part, period_s=res.indices["period_s"]["value"], n_boot=n_boot)
            said.append("direct estimate: no gait period of its own; it used the fit's")
        except GaitfitError as e:
            return None, [f"direct estimate not available: {' '.join(str(e).split())}"]
    for name, keys in _AGREE:
        a, b = _entry(res.indices, keys), _entry(d, keys)
        if not a or not b or a.get("value") is None or b.get("value") is None:
            continue
        if a.get("stderr") is None or b.get("stderr") is None:
            continue
        se = math.hypot(a["stderr"], b["stderr"])
        if abs(a["value"] - b["value"]) > 2.0 * se:
            said.append(
                f"fit and direct estimate disagree on the {name}: fit {format_entry(a)}, "
                f"direct {format_entry(b)} (more than 2 combined standard errors; the model "
                "may not follow this walker)"
            )
    return d, said


def input_result(path, traj: Trajectory, res) -> dict:
    """The result JSON of one fitted input (:func:`gaitfit.results.result_json`), with
    the reader's warnings first and, for 3D input, the ``direct`` block beside the fit."""
    d = result_json(res, str(path))
    d["warnings"] = list(res.extra.get("reader_warnings", ())) + d["warnings"]
    if traj.dim == 3:
        d["direct"], said = direct_block(traj, res)
        d["warnings"] += said
    return d


def analyze_path(
    path,
    *,
    period_s=None,
    joints=None,
    asf=None,
    options=None,
    azimuth_deg=None,
    elevation_deg=None,
    facing=None,
    mapping=None,
) -> dict:
    """Load and fit one input file (:func:`fit_input`); raises GaitfitError on bad input.

    Videos are tracked first; the tracker's viewing azimuth joins the 2D multi-start,
    a known camera (``azimuth_deg`` / ``elevation_deg``, deg) is held fixed."""
    traj, res = fit_input(
        path,
        period_s=period_s,
        joints=joints,
        asf=asf,
        options=options,
        azimuth_deg=azimuth_deg,
        elevation_deg=elevation_deg,
        facing=facing,
        mapping=mapping,
    )
    return input_result(path, traj, res)


def analyze_inputs(
    inputs,
    *,
    period_s=None,
    joints=None,
    asf=None,
    options=None,
    azimuth_deg=None,
    elevation_deg=None,
    facing=None,
    mapping=None,
) -> list[dict]:
    """Fit every input; a failure becomes ``{"input": path, "error": message}``."""
    results = []
    for path in inputs:
        try:
            results.append(
                analyze_path(
                    path,
                    period_s=period_s,
                    joints=joints,
                    asf=asf,
                    options=options,
                    azimuth_deg=azimuth_deg,
                    elevation_deg=elevation_deg,
                    facing=facing,
                    mapping=mapping,
                )
            )
        except GaitfitError as e:
            results.append({"input": str(path), "error": " ".join(str(e).split())})
    return results


def format_table(results: list[dict]) -> str:
    """Short human-readable table of result JSON objects."""
    lines = []
    for r in results:
        lines.append(f"== {r.get('input')}")
        if r.get("error"):
            lines.append(f"   error: {r['error']}")
            continue
        kind = CM_WIDTHS_WORDS.get(r.get("cm_widths"))
        lines.append(
            f"   center of moment Cm     {format_entry(r['cm'])}" + (f"  ({kind})" if kind else "")
        )
        lines.append(f"   torsion ratio (sh/hip)  {format_entry(r['torsion_ratio'])}")
        lines.append(f"   shoulder/hip size ratio {format_entry(r['shoulder_hip_ratio'])}")
        lines.append(f"   period (s)              {format_entry(r['period_s'])}")
        lines.append(f"   Cutting torsion (deg)   {format_entry(r['cutting_torsion_deg'], 2)}")
        for part in ("shoulder", "hip"):
            rot = r[f"{part}_rotation_deg"]
            lines.append(
                f"   {part:8s} rotation (deg) x {format_entry(rot['x'], 2)}  "
                f"y {format_entry(rot['y'], 2)}  z {format_entry(rot['z'], 2)}"
            )
        f = r["fit"]
        lines.append(
            f"   fit: converged={f['converged']} rms={f['rms_residual']:.3g} {f['units']} "
            f"frames={f['frames']} iterations={f['iterations']}"
        )
        if f.get("model_error"):
            lines.append(
                "   stderr: includes the model error of a real walker seen in one view "
                "(docs/conventions.md)"
            )
        for w in r.get("warnings", []):
            lines.append(f"   warning: {w}")
    return "\n".join(lines)


def _random_rotation(rng) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def roundtrip(
    pattern_name: str,
    *,
    exaggerate: float = 0.0,
    azimuth: float | None = None,
    noise: float = 0.0,
    cycles: float = 3.0,
    seed: int = 0,
    fps: float = 60.0,
    torso_mm: float = 500.0,
    limb_deg=None,
    known_view: bool = False,
    elevation: float = 0.0,
) -> dict:
    """Synthesize a pattern, observe it, fit it, and compare with the truth.

    ``azimuth=None``: 3D trajectories in millimetres in a random orientation with Gaussian
    noise of SD ``noise`` mm.  Otherwise a point-light video at that azimuth (45 = the
    thesis's observer) and ``elevation`` with sensor noise SD ``noise`` (8-bit levels),
    tracked and fitted (``known_view``: with the camera given to the fit, as
    ``analyze --azimuth --elevation``).
    """
    from ..model.patterns import exaggerate as _exaggerate
    from ..model.patterns import pattern
    from ..model.walker import synthesize

    if not math.isfinite(noise) or noise < 0:
        raise GaitfitError(f"--noise must be >= 0, got {noise}")
    rng = np.random.default_rng(seed)
    params = pattern(pattern_name, torso_length=torso_mm)
    if exaggerate:
        params = _exaggerate(params, exaggerate)
    if limb_deg is not None:
        params = params.replace(limb_deg=limb_deg)
    if azimuth is None:
        traj = synthesize(params, fps=fps, cycles=cycles, units="mm")
        R = _random_rotation(rng)
        pos = traj.positions @ R.T + rng.uniform(-2000, 2000, 3)
        pos = pos + rng.normal(scale=noise, size=pos.shape) if noise > 0 else pos
        obs = traj.with_positions(pos)
        est = analyze_trajectory(obs, input_name=f"roundtrip:{pattern_name}:3d")
        view = "3d"
    else:
        from ..model.camera import Camera
        from ..video.render import render_video

        traj = synthesize(params.replace(torso_length=1.0), fps=30.0, cycles=cycles)
        cam = Camera(
            azimuth_deg=float(azimuth),
            elevation_deg=float(elevation),
            scale=110.0,
            image_size=(640, 480),
        )
        with tempfile.TemporaryDirectory() as d:
            vid = Path(d) / "walker.mkv"
            # depth occlusion (the thesis's z-buffer) lets the tracker tell left from right
            render_video(traj, cam, vid, noise=noise, seed=seed, occlusion="depth")
            view_kw = (
                {"azimuth_deg": float(azimuth), "elevation_deg": float(elevation)}
                if known_view
                else {}
            )
            est = analyze_path(vid, **view_kw)
        est["input"] = f"roundtrip:{pattern_name}:az{azimuth:g}"
        view = f"azimuth {azimuth:g}"
    truth = {
        "cm": float(params.cm),
        "torsion_ratio": float(params.torsion_ratio),
        "shoulder_hip_ratio": float(params.shoulder_hip_ratio),
        "shoulder_rotation_deg": dict(
            zip("xyz", np.asarray(params.shoulder_rotation_deg).tolist(), strict=True)
        ),
        "hip_rotation_deg": dict(
            zip("xyz", np.asarray(params.hip_rotation_deg).tolist(), strict=True)
        ),
    }
    errors = {}
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        v = est[k]["value"]
        errors[k] = None if v is None else v - truth[k]
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        errors[part] = {
            ax: (
                None if est[part][ax]["value"] is None else est[part][ax]["value"] - truth[part][ax]
            )
            for ax in "xyz"
        }
    return {
        "pattern": pattern_name,
        "exaggerate_percent": exaggerate,
        "view": view,
        "noise": noise,
        "truth": truth,
        "estimate": est,
        "error": errors,
    }


def format_roundtrip(res: dict) -> str:
    """Truth / estimate / error table of a :func:`roundtrip` result."""
    est, tru, err = res["estimate"], res["truth"], res["error"]
    lines = [f"roundtrip {res['pattern']} ({res['view']}, noise {res['noise']:g})"]
    lines.append(f"   {'index':22s} {'truth':>10s} {'estimate':>22s} {'error':>10s}")
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        e = err[k]
        lines.append(
            f"   {k:22s} {tru[k]:10.4f} {format_entry(est[k], 4):>22s} "
            f"{('null' if e is None else f'{e:+.4f}'):>10s}"
        )
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        for ax in "xyz":
            e = err[part][ax]
            lines.append(
                f"   {part[:-4] + ' ' + ax:22s} {tru[part][ax]:10.3f} "
                f"{format_entry(est[part][ax], 3):>22s} {('null' if e is None else f'{e:+.3f}'):>10s}"
            )
    for w in est.get("warnings", []):
        lines.append(f"   warning: {w}")
    return "\n".join(lines)
