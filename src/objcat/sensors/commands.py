"""``objcat stereo``: a rectified image pair and its calibration to an organized cloud."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "stereo", help="rectified left/right images to an organized cloud (OpenCV SGBM)",
        description="Match a rectified stereo pair with OpenCV's semi-global matcher, turn "
                    "disparity into depth (z = f b / d, within the stereo preset's range) "
                    "and write the organized cloud of the left camera.")
    p.add_argument("left", type=Path, help="left image (PNG, grey or colour)")
    p.add_argument("right", type=Path, help="right image, same size")
    p.add_argument("--calib", type=Path, required=True,
                   help='JSON {"width", "height", "fx", "fy", "cx", "cy", "baseline"} '
                        "(pixels, metres)")
    p.add_argument("--out", type=Path, required=True, help="cloud file (.pcd, .ply, .npz)")
    p.add_argument("--num-disparities", type=int, default=128,
                   help="disparity search range in px, a multiple of 16 (default 128)")
    p.add_argument("--block-size", type=int, default=5, help="matching window (odd, px)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_stereo)


def run_stereo(args: argparse.Namespace) -> int:
    import time

    from objcat.console import print_json, print_table
    from objcat.errors import InputError
    from objcat.io.clouds import write_cloud
    from objcat.sensors.stereo import MatcherParams, StereoCalibration, read_image, stereo_cloud

    calibration = StereoCalibration.from_json_file(args.calib)
    params = MatcherParams(num_disparities=args.num_disparities, block_size=args.block_size)
    left, right = read_image(args.left), read_image(args.right)
    if left.shape[:2] != right.shape[:2]:
        raise InputError(args.right, f"is {right.shape[1]} x {right.shape[0]} but the left "
                         f"image is {left.shape[1]} x {left.shape[0]}")
    started = time.perf_counter()
    cloud = stereo_cloud(left, right, calibration, params)
    ms = (time.perf_counter() - started) * 1000
    write_cloud(cloud, args.out)
    summary = {"out": str(args.out), "shape": list(cloud.shape), "valid": cloud.n_valid,
               "valid_fraction": round(cloud.n_valid / cloud.size, 4), "ms": round(ms, 1)}
    if args.json:
        print_json(summary)
    else:
        print_table(list(summary.items()), ["property", "value"])
    return 0
