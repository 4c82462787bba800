"""The label server under hostile or odd requests: symlink loops in the scenes folder,
very long paths, NaN plane numbers, the Host header a browser sends for ``[::1]``, and
request bodies larger than any operation: a 4xx answer, never a 500 or a dead server."""

from __future__ import annotations

import http.client
import os
import urllib.parse

import pytest
from label_helpers import get_json, serve
from test_label import make_app, synthetic_scene


@pytest.fixture
def scans(tmp_path):
    folder = tmp_path / "scans"
    folder.mkdir()
    synthetic_scene(folder / "wall2.npz")
    return folder


def raw(url: str, method: str, path: str, body: bytes | None = None,
        headers: dict | None = None) -> tuple[int, bytes]:
    parts = urllib.parse.urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=60)
    try:
        connection.request(method, path, body=body, headers={
            "Content-Type": "application/json", **(headers or {})})
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def test_symlink_loops_in_the_scenes_folder(scans, tmp_path):
    os.symlink("loop.npz", scans / "loop.npz")  # a file link to itself
    os.symlink(".", scans / "again")  # a folder link to its own folder
    app = make_app(scans, tmp_path / "ds.json")  # starts
    with serve(app) as url:
        status, state = get_json(f"{url}/api/state")
        assert status == 200 and state["scenes"] == ["wall2.npz"]
        os.symlink("later.npz", scans / "later.npz")  # a loop that appears while serving
        assert get_json(f"{url}/api/scene?path=wall2.npz")[0] == 200
        assert get_json(f"{url}/api/scene?path=loop.npz")[0] == 403
        assert get_json(f"{url}/api/scene?path=again/wall2.npz")[0] == 200


def test_odd_requests_get_4xx_answers(scans, tmp_path):
    with serve(make_app(scans, tmp_path / "ds.json")) as url:
        long = "a/" * 2500 + "x.npz"
        assert get_json(f"{url}/api/scene?path={long}")[0] == 403
        status, body = raw(url, "POST", "/api/op",
                           b'{"op": "add", "path": "wall2.npz", "class": "box", '
                           b'"planes": [NaN]}')
        assert status == 422 and b"planes" in body
        port = urllib.parse.urlsplit(url).port
        assert raw(url, "GET", "/api/state", headers={"Host": f"[::1]:{port}"})[0] == 200
        assert raw(url, "GET", "/api/state", headers={"Host": f"[::2]:{port}"})[0] == 400
        status, _ = raw(url, "POST", "/api/op", body=b" " * (5 << 20))
        assert status == 413
        assert get_json(f"{url}/api/state")[0] == 200  # still serving
