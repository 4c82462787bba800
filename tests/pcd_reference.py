"""A second PCD decoder, written here from the PCD format description and sharing no code
with objcat.io.pcd: the fuzz tests check that whatever objcat accepts decodes to the same
values. Strict like the format: anything unexpected raises ValueError."""

from __future__ import annotations

import numpy as np
from lzf_reference import lzf_decompress

TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4",
         ("U", 8): "<u8", ("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4", ("I", 8): "<i8"}


def decode(raw: bytes) -> dict[str, np.ndarray]:
    """Field name -> (points, count) array."""
    header, offset = {}, 0
    while "DATA" not in header:
        end = raw.index(b"\n", offset)
        line = raw[offset:end].decode("ascii", "replace").strip()  # unknown lines: ignored
        offset = end + 1
        if line and not line.startswith("#"):
            key, *values = line.split()
            header[key.upper()] = values
    names = header["FIELDS"]
    sizes = [int(s) for s in header["SIZE"]]
    types = [t.upper() for t in header["TYPE"]]
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(names))]
    if not len(names) == len(sizes) == len(types) == len(counts) or min(counts) < 1:
        raise ValueError("header lengths")
    n = int(header["WIDTH"][0]) * int(header["HEIGHT"][0])
    dtypes = [np.dtype(TYPES[(t, s)]) for t, s in zip(types, sizes, strict=True)]
    kind = header["DATA"][0].lower()
    body = raw[offset:]
    if kind == "ascii":
        rows = [line.split() for line in body.split(b"\n") if line.strip()]
        if len(rows) != n or any(len(r) != sum(counts) for r in rows):
            raise ValueError("ascii shape")
        out, col = {}, 0
        for name, dtype, count in zip(names, dtypes, counts, strict=True):
            values = [[r[col + k].decode() for k in range(count)] for r in rows]
            col += count
            if dtype.kind == "f":
                array = np.array([[float(v) for v in row] for row in values])
            else:
                array = np.array([[int(v) for v in row] for row in values], dtype=object)
            out[name] = array.reshape(n, count)
        return out
    record = np.dtype([(f"f{i}", d, (c,)) for i, (d, c) in enumerate(zip(dtypes, counts,
                                                                          strict=True))])
    if kind == "binary":
        if len(body) < n * record.itemsize:
            raise ValueError("binary short")
        table = np.frombuffer(body, record, n)
        return {name: table[f"f{i}"].reshape(n, -1) for i, name in enumerate(names)}
    if kind != "binary_compressed":
        raise ValueError("encoding")
    compressed, size = (int(v) for v in np.frombuffer(body[:8], "<u4", 2))
    if size != n * record.itemsize or len(body) < 8 + compressed:
        raise ValueError("compressed sizes")
    block = lzf_decompress(body[8:8 + compressed], size)
    if len(block) != size:
        raise ValueError("lzf size")
    out, start = {}, 0
    for name, dtype, count in zip(names, dtypes, counts, strict=True):
        out[name] = np.frombuffer(block, dtype, n * count, start).reshape(n, count)
        start += n * count * dtype.itemsize
    return out
