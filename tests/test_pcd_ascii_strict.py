"""PCD ascii values mean what they say: a value that does not fit its field, a number cut
by the end of the file, extra values or lines are errors naming the file, not silently
changed data."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from objcat.errors import InputError
from objcat.io.pcd import decode_pcd

HEADER = ("VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 {size}\nTYPE F F F {type}\n"
          "COUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA ascii\n")


def pcd(rows: str, n: int = 2, type_: str = "U", size: int = 4) -> bytes:
    return (HEADER.format(n=n, type=type_, size=size) + rows).encode()


@pytest.mark.parametrize("raw, problem", [
    (pcd("1 2 3 -1\n4 5 6 7\n"), "-1 is outside 0..4294967295"),
    (pcd("1 2 3 300\n4 5 6 7\n", size=1), "300 is outside 0..255"),
    (pcd("1 2 3 200\n4 5 6 7\n", type_="I", size=1), "200 is outside -128..127"),
    (pcd("1 2 3 1\n4 5 6 3"), "ends inside a line"),  # "30" cut to "3"
    (pcd("1 2 3 1 9\n4 5 6 7\n"), "point 0 has 5 values"),
    (pcd("1 2 3 1\n4 5 6 7 8\n"), "point 1 has 5 values"),
    (pcd("1 2 3 1\n4 5 6\n7\n"), "3 lines"),
    (pcd("1 2 3 1\n4 5 6 7\n8 9 10 11\n"), "3 lines, header promises 2"),
    (pcd("1 2 1e39 1\n4 5 6 7\n"), "1e39 is out of range"),
    (pcd("1 2 3 1.5\n4 5 6 7\n"), "not an integer"),
])
def test_bad_ascii_values_are_errors(raw, problem):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no raw numpy overflow warning either
        with pytest.raises(InputError, match=problem) as caught:
            decode_pcd(raw, "scene.pcd")
    assert caught.value.source == "scene.pcd"


def test_good_ascii_values_still_read():
    cloud = decode_pcd(pcd("1 2 inf 4294967295\r\nnan 5 -6e-3 0\n\n"), "scene.pcd")
    assert cloud.labels.tolist() == [4294967295, 0]
    assert np.isinf(cloud.points[0, 2]) and np.isnan(cloud.points[1, 0])
    assert cloud.points[1, 2] == np.float32(-6e-3)
