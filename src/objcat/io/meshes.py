"""CAD models (OFF, STL ascii/binary, OBJ, PLY) to and from the :class:`Mesh` value.

trimesh parses STL, OBJ and PLY (triangulating polygons by fans); OFF we parse
ourselves, since trimesh 5.2 fails on OFF files that mix polygon sizes under NumPy 2.
We load with ``process=False`` and clean the result ourselves, because models
collected from the web are "polygon soups": every face with its own copies of its
vertices (STL always), repeated faces, slivers of zero area, vertices no face uses. The
cleaning makes no scale assumption: vertices merge only when exactly equal, and a face
counts as degenerate when its area is below ``1e-12`` of the squared bounding-box
diagonal. Orientation and scale stay as in the file; normalising them is the job of the
stage that renders views.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from objcat.errors import InputError
from objcat.geometry.mesh import Mesh
from objcat.io.atomic import atomic_write_bytes
from objcat.io.files import check_readable, read_bytes

MESH_FORMATS = (".off", ".stl", ".obj", ".ply")
DEGENERATE_AREA = 1e-12


def clean_soup(vertices: np.ndarray, faces: np.ndarray,
               face_parts: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Merge identical vertices, drop degenerate and repeated faces and unused vertices.

    Returns (vertices, faces, face_parts) with faces re-indexed; kept vertices and faces
    stay in the file's order, so a clean mesh comes back unchanged.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    unique, first, inverse = np.unique(vertices, axis=0, return_index=True,
                                       return_inverse=True)
    order = np.argsort(first)  # keep the file's vertex order (first occurrence)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    unique, faces = unique[order], rank[inverse.reshape(-1)][faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) \
        & (faces[:, 0] != faces[:, 2])
    unique_finite = np.isfinite(unique).all(axis=1)
    keep &= unique_finite[faces].all(axis=1)
    if keep.any():
        corners = unique[faces[keep]]
        span = unique[unique_finite].max(axis=0) - unique[unique_finite].min(axis=0)
        area2 = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                        corners[:, 2] - corners[:, 0]), axis=1)
        keep[np.flatnonzero(keep)] = area2 > 2 * DEGENERATE_AREA * float(span @ span)
    # A face repeated (in any winding) is kept once.
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    repeated = np.ones(len(faces), bool)
    repeated[first] = False
    keep &= ~repeated
    faces = faces[keep]
    used, faces = np.unique(faces, return_inverse=True)
    parts = None if face_parts is None else np.asarray(face_parts)[keep]
    return unique[used], faces.reshape(-1, 3), parts


def read_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Read a triangle mesh; polygons are triangulated and the soup cleaned (see module)."""
    import trimesh

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in MESH_FORMATS:
        raise InputError(path, f"unknown mesh format {suffix!r} (known: {', '.join(MESH_FORMATS)})")
    check_readable(path, "mesh file")
    if suffix == ".ply":
        check_ply_counts(read_bytes(path, "PLY file"), path)
    try:
        if suffix == ".off":
            vertices, faces = read_off(path)
        else:
            # force="mesh" joins the geometries of a multi-object file in world coordinates.
            loaded = trimesh.load(path, file_type=suffix[1:], process=False, force="mesh")
            vertices = np.asarray(loaded.vertices)
            faces = np.asarray(getattr(loaded, "faces", np.empty((0, 3), np.int64)))
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - trimesh raises anything on a corrupt file
        raise InputError(path, f"not a readable {suffix[1:].upper()} mesh "
                         f"({type(exc).__name__}: {exc})") from None
    if vertices.ndim != 2 or vertices.shape[1:] != (3,) or not np.issubdtype(
            vertices.dtype, np.number):
        raise InputError(path, "mesh vertices are not x y z triples (a vertex with fewer "
                         "coordinates?)")
    if len(faces) == 0:
        raise InputError(path, "mesh has no faces")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(path, "mesh faces are not triangles of vertex indices")
    if faces.min() < 0 or faces.max() >= len(vertices):
        bad = faces[(faces < 0) | (faces >= len(vertices))].flat[0]
        raise InputError(path, f"a face refers to vertex {bad}, but the mesh has "
                         f"{len(vertices)} vertices (0..{len(vertices) - 1})")
    vertices, faces, _ = clean_soup(vertices, faces)
    if len(faces) == 0:
        raise InputError(path, "mesh has no faces (all are degenerate)")
    return Mesh(vertices, faces)


def read_off(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and fan-triangulated faces of an OFF file (also COFF/NOFF: extra vertex
    columns and per-face colours are ignored)."""
    lines = [line.split("#", 1)[0].split() for line in
             read_bytes(path, "OFF file").decode("ascii", "replace").splitlines()]
    lines = [words for words in lines if words]
    if not lines or not lines[0][0].upper().endswith("OFF"):
        raise InputError(path, "not a readable OFF mesh (no OFF keyword)")
    counts = lines[0][1:] or lines[1]
    body = lines[1:] if lines[0][1:] else lines[2:]
    try:
        n_vertices, n_faces = int(counts[0]), int(counts[1])
        if len(body) < n_vertices + n_faces:
            raise ValueError(f"{len(body)} lines for {n_vertices} vertices + {n_faces} faces")
        vertices = np.array([[float(v) for v in words[:3]] for words in body[:n_vertices]])
        triangles = []
        for number, words in enumerate(body[n_vertices:n_vertices + n_faces]):
            corners = [int(i) for i in words[1:1 + int(words[0])]]
            if len(corners) != int(words[0]) or len(corners) < 3:
                raise ValueError(f"face {number} declares {words[0]} corners and lists "
                                 f"{len(corners)}")
            triangles += [(corners[0], corners[k], corners[k + 1])
                          for k in range(1, len(corners) - 1)]
    except (IndexError, ValueError) as exc:
        raise InputError(path, f"not a readable OFF mesh ({exc})") from None
    faces = np.array(triangles, dtype=np.int64).reshape(-1, 3)
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise InputError(path, "OFF face refers to a vertex that does not exist")
    return vertices.reshape(-1, 3), faces


def check_ply_counts(raw: bytes, path: Path) -> None:
    """An ascii PLY mesh holds a line for every element its header declares, and every
    face line lists as many corners as it says (trimesh reads short files silently)."""
    from objcat.io.ply import parse_ply_header

    try:
        header = parse_ply_header(raw, path)
    except InputError as exc:
        raise InputError(path, f"not a readable PLY mesh ({exc.problem})") from None
    if header.format != "ascii":
        return
    lines = [line.split() for line in raw[header.data_offset:].split(b"\n")]
    lines = [words for words in lines if words]
    declared = sum(e.count for e in header.elements)
    if len(lines) < declared:
        raise InputError(path, f"PLY ascii data has {len(lines)} lines, the header declares "
                         f"{declared} elements (truncated?)")
    start = 0
    for element in header.elements:
        rows = lines[start:start + element.count]
        start += element.count
        lists = [p for p in element.properties if p.count_dtype is not None]
        if element.name != "face" or len(element.properties) != 1 or len(lists) != 1:
            continue
        for number, words in enumerate(rows):
            if not words[0].isdigit() or len(words) != 1 + int(words[0]):
                raise InputError(path, f"PLY face {number} declares {words[0].decode()!r} "
                                 f"corners and lists {len(words) - 1}")


def _ply_bytes(mesh: Mesh, encoding: str) -> bytes:
    """PLY with double-precision vertices (trimesh writes float32, which loses bits)."""
    fmt = "binary_little_endian" if encoding == "binary" else "ascii"
    header = (f"ply\nformat {fmt} 1.0\ncomment written by objcat\n"
              f"element vertex {len(mesh.vertices)}\nproperty double x\nproperty double y\n"
              f"property double z\nelement face {len(mesh.faces)}\n"
              "property list uchar int vertex_indices\nend_header\n").encode("ascii")
    if encoding == "ascii":
        body = "".join(f"{x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in mesh.vertices.tolist())
        body += "".join(f"3 {a} {b} {c}\n" for a, b, c in mesh.faces.tolist())
        return header + body.encode("ascii")
    faces = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    faces["n"], faces["v"] = 3, mesh.faces
    return header + mesh.vertices.astype("<f8").tobytes() + faces.tobytes()


def encode_mesh(mesh: Mesh, suffix: str, encoding: str = "binary") -> bytes:
    """The bytes of a mesh file; ``encoding`` ('binary' or 'ascii') matters for STL and PLY."""
    import trimesh

    suffix = suffix.lower()
    if suffix not in MESH_FORMATS:
        raise InputError(suffix, f"cannot write mesh format (known: {', '.join(MESH_FORMATS)})")
    if encoding not in ("binary", "ascii"):
        raise InputError("encoding", f"must be 'binary' or 'ascii', got {encoding!r}")
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    if suffix == ".stl":
        data = tm.export(file_type="stl" if encoding == "binary" else "stl_ascii")
    elif suffix == ".ply":
        data = _ply_bytes(mesh, encoding)
    elif suffix == ".obj":
        data = trimesh.exchange.obj.export_obj(tm, include_normals=False, include_color=False,
                                               include_texture=False, digits=17)
    else:
        data = trimesh.exchange.off.export_off(tm, digits=17)
    return data.encode("ascii") if isinstance(data, str) else data


def write_mesh(mesh: Mesh, path: str | os.PathLike[str], encoding: str = "binary") -> None:
    """Write a mesh atomically; the suffix picks the format."""
    if len(mesh.faces) == 0:
        raise InputError(path, "mesh has no faces")
    atomic_write_bytes(path, encode_mesh(mesh, Path(path).suffix, encoding))
