"""``objcat label``: label a folder of scans in the browser."""

from __future__ import annotations

import argparse
import socket
import threading
import webbrowser
from pathlib import Path

from objcat.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    label = subparsers.add_parser(
        "label", help="label plane sets of scans as class examples in a web page",
        description="Serve a local web page that shows each scan's plane segmentation; "
                    "click planes, pick a class and save examples into DATASET.json.")
    label.add_argument("scenes_dir", type=Path, metavar="SCENES_DIR",
                       help="folder of scans (.pcd, .npz); only files inside it are served")
    label.add_argument("--dataset", type=Path, required=True, metavar="DATASET.json",
                       help="examples file to read and update (created on the first save)")
    label.add_argument("--host", default="127.0.0.1",
                       help="interface to listen on (default 127.0.0.1; the page has no "
                            "login, so only expose it on a trusted network)")
    label.add_argument("--port", type=int, default=8765, help="port (default 8765)")
    label.add_argument("--no-browser", action="store_true", help="do not open a browser")
    label.add_argument("--no-cache", action="store_true",
                       help="keep segmentations in memory only (default: also cache them "
                            "in a hidden folder next to the dataset)")
    label.set_defaults(func=run_label)


def check_port(host: str, port: int) -> None:
    if not 0 < port < 65536:
        raise InputError("--port", f"must be 1-65535, got {port}")
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as probe:
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise InputError(f"{host}:{port}", f"cannot listen there ({exc.strerror}); "
                             "choose another --port") from None


def run_label(args: argparse.Namespace) -> int:
    import uvicorn

    from objcat.label.app import create_app
    from objcat.label.paths import list_scenes
    from objcat.relational.examples import load_examples

    if not args.scenes_dir.is_dir():
        raise InputError(args.scenes_dir, "not a folder")
    if not list_scenes(args.scenes_dir):
        raise InputError(args.scenes_dir, "has no scans (.pcd or .npz files)")
    if args.dataset.exists():
        load_examples(args.dataset)  # a broken dataset is reported before serving
    elif not args.dataset.parent.is_dir():
        raise InputError(args.dataset, "its folder does not exist")
    loopback = ["127.0.0.1", "localhost", "::1"]
    hosts = ["*"] if args.host in ("0.0.0.0", "::") else sorted({args.host, *loopback})
    app = create_app(args.scenes_dir, args.dataset, disk_cache=not args.no_cache,
                     allowed_hosts=hosts)
    check_port(args.host, args.port)
    url = f"http://{args.host if ':' not in args.host else f'[{args.host}]'}:{args.port}/"
    print(f"objcat label: {url}  (dataset {args.dataset}; Ctrl+C to stop)", flush=True)
    if not args.no_browser:
        threading.Timer(0.8, webbrowser.open, args=(url,)).start()
    uvicorn.Server(uvicorn.Config(app, host=args.host, port=args.port,
                                  log_level="warning")).run()
    return 0
