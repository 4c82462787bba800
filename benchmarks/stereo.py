"""Stereo matching against the stereo noise model, on simulator-rendered textured pairs.

For each seed, the ``home`` family's scene 0 is rendered as a rectified textured pair
through the ``stereo`` preset (Bumblebee2: 640 x 480, f = 513.5 px, b = 12 cm;
:func:`objcat.sensors.stereo.render_stereo_pair`), matched with OpenCV SGBM
(:func:`sgbm_disparity`, default :class:`MatcherParams`), and compared with the exact
depth at pixels whose true depth is 1-2 m, away from depth edges (3 px) and outside the
left border the matcher cannot see (num_disparities px). Prints one JSON line per seed
and a summary: matched fraction, gross errors (|d error| > 1 px), disparity bias and
standard deviation, and ``z_rms_ratio`` = RMS depth error / RMS of the model's
sigma_z = z^2 sigma_d / (f b) (sigma_d = 0.2 px) over the same pixels (goal: within
0.8-1.2). Nothing here was tuned on these seeds: the texture and matcher settings were
fixed before the first run (seed 0 was looked at while writing the code; report 1+).

    .venv/bin/python benchmarks/stereo.py [--seeds 1 2 3]
"""

from __future__ import annotations

import argparse
import json
import statistics

import numpy as np

from objcat import runtime

runtime.configure()  # numba's threads and layer, before a stage imports numba


def measure(seed: int) -> dict:
    from scipy import ndimage

    from objcat.scenes.generate import CONFIGS, generate_scene, scene_rng
    from objcat.sensors.noise import depth_edges
    from objcat.sensors.presets import get_sensor
    from objcat.sensors.stereo import (
        MatcherParams,
        StereoCalibration,
        render_stereo_pair,
        sgbm_disparity,
    )

    sensor = get_sensor("stereo")
    calibration = StereoCalibration(sensor.intrinsics, sensor.noise.baseline)
    scene = generate_scene(CONFIGS["home"], sensor, scene_rng(seed, 0))
    meshes = [p.mesh for p in scene.objects] + [scene.room]
    left, right, z = render_stereo_pair(meshes, calibration, scene.camera_pose, seed=seed)
    params = MatcherParams()
    d = sgbm_disparity(left, right, params)
    fb = calibration.focal_baseline
    edges = ndimage.binary_dilation(depth_edges(z), iterations=3)
    with np.errstate(invalid="ignore"):
        wanted = np.isfinite(z) & (z >= 1.0) & (z <= 2.0) & ~edges
    wanted[:, : params.num_disparities] = False
    matched = wanted & np.isfinite(d)
    error = d[matched] - fb / z[matched]
    gross = np.abs(error) > 1.0
    good = error[~gross]
    z_true = z[matched][~gross]
    z_error = fb / d[matched][~gross] - z_true
    model = z_true**2 * sensor.noise.sigma_disparity / fb
    return {"seed": seed, "pixels": int(wanted.sum()),
            "matched": round(float(matched.sum() / max(wanted.sum(), 1)), 4),
            "gross": round(float(gross.mean()), 5),
            "disparity_bias_px": round(float(good.mean()), 4),
            "disparity_std_px": round(float(good.std()), 4),
            "z_rms_mm": round(float(np.sqrt(np.mean(z_error**2)) * 1000), 3),
            "model_rms_mm": round(float(np.sqrt(np.mean(model**2)) * 1000), 3),
            "z_rms_ratio": round(float(np.sqrt(np.mean(z_error**2) / np.mean(model**2))), 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    rows = []
    for seed in args.seeds:
        rows.append(measure(seed))
        print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"summary": "stereo", "seeds": args.seeds,
                      "median_z_rms_ratio": statistics.median(r["z_rms_ratio"] for r in rows),
                      "median_matched": statistics.median(r["matched"] for r in rows),
                      "median_disparity_std_px": statistics.median(
                          r["disparity_std_px"] for r in rows)}))


if __name__ == "__main__":
    main()
