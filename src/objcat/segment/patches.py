"""Object segmentation by grouping surface patches (LCCP-style, Stein et al. 2014;
Richtsfeld et al. 2012's patch grouping made the mOSD data set).

Euclidean clustering joins everything that touches: two stacked boxes, a mug against a
box. The plane segmentation already cuts every object into its faces; this module puts
the faces back together, and only where they belong together:

* **Patches.** The planar regions of the frame's segmentation (``segment_planes``) and the
  smooth curved remainder (a mug's body): pixels no plane took, eroded so that the thin
  unlabelled bands along every edge between faces drop out, then split into connected
  components. Patches smaller than ``min_patch`` pixels are not patches.
* **Adjacency.** Between patches lie those unlabelled edge bands, so two patches touch
  when a ray along an image row or column leaves one, crosses only non-patch pixels (at
  most ``reach`` of them) and enters the other at a 3D distance below ``gap``.
* **Convexity.** Two touching patches are joined when one of them is curved (it
  touches some patch at a smooth edge, normals within ``smooth_angle``: a strip of a
  cylinder, of a bowl's inside) or the edge between them is convex:
  each patch's centroid lies behind (on the far side from the sensor of) the other's
  fitted plane, or at most ``concave_tol`` in front of it. On a convex object every face
  lies behind every other face's plane; the front face of a box standing on another box
  lies above the lower box's top plane (in front of it), so the edge is concave and the
  two boxes stay apart. Patches of two objects that only touch in depth, not in the
  image, never meet here (the clustering has separated them already).
* **Evidence.** A curved group (all its patches curved) is an object of its own only
  when a concave edge separates it from another group; without one its patches merely
  did not meet the others' (a pot's inside and outside across the rim). A group with
  a face (a patch with only sharp edges) is kept apart (two boxes side by side).
* **The rest.** Every other pixel of a cluster (edge bands, small patches, noise) goes to
  the group it is connected to in the image (multi-source flood fill, 3D steps below
  ``gap``), so the groups cover the cluster.

Grouping happens inside each Euclidean cluster: it only ever splits clusters. Everything
here runs on organized clouds; the compiled loops touch each pixel a few times.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import ndimage

from objcat.errors import check_positive

NONE = -1


class PatchGrouper:
    """Split Euclidean clusters into objects by patch adjacency and convexity.

    min_patch:    smallest patch (pixels inside the cluster) that takes part in grouping.
    erode:        the curved remainder is eroded by this many pixels before it is cut
                  into components (the edge bands between faces are thinner).
    reach:        longest run of non-patch pixels a contact ray may cross (pixels).
    gap:          largest 3D distance across a contact or a flood-fill step (metres).
    concave_tol:  how far a patch's centroid may lie in front of its neighbour's plane
                  before the edge between them counts as concave (metres).
    min_contact:  fewest contact rays that make two patches touch.
    min_group:    a group of fewer patch pixels is no object of its own (a mug's handle,
                  a box's narrow side face): the flood fill gives its pixels to the
                  groups next to it.
    smooth_angle: a patch touching another whose normal differs by less than this
                  (degrees) is part of a curved surface and joins every patch it
                  touches: the inside of a bowl or a pot is concave, yet its
                  region-growing strips turn by only 15-30 degrees from one to the
                  next, while the faces of boxes meet at sharp angles.
    """

    def __init__(self, min_patch: int = 120, erode: int = 3, reach: int = 8,
                 gap: float = 0.03, concave_tol: float = 0.01, min_contact: int = 3,
                 smooth_angle: float = 40.0, min_group: int = 600):
        check_positive("gap", gap)
        check_positive("reach", reach)
        self.min_patch = min_patch
        self.erode = erode
        self.reach = reach
        self.gap = gap
        self.concave_tol = concave_tol
        self.min_contact = min_contact
        self.smooth_angle = smooth_angle
        self.min_group = min_group

    def split(self, grid: np.ndarray, plane_labels: np.ndarray,
              clusters: np.ndarray) -> np.ndarray:
        """New cluster ids (H, W) (-1 outside every cluster): each input cluster (ids >= 0
        in ``clusters``, (H, W)) split into its groups of convexly joined patches.

        grid:         (H, W, 3) organized points (NaN where invalid).
        plane_labels: (H, W) plane region of each pixel, -1 where none.
        """
        h, w = clusters.shape
        patches = self.patches(grid, plane_labels, clusters)
        n = int(patches.max(initial=-1)) + 1
        if n == 0:
            return clusters.copy()
        pts = np.ascontiguousarray(grid, dtype=np.float64)
        centroid, normal = _patch_planes(pts.reshape(-1, 3), patches.reshape(-1), n)
        pairs = _contacts(pts, patches, self.reach, self.gap)
        root = np.arange(n)
        if len(pairs):
            keys, counts = np.unique(pairs[:, 0] * n + pairs[:, 1], return_counts=True)
            a, b = keys[counts >= self.min_contact] // n, keys[counts >= self.min_contact] % n
            a_in_b = np.einsum("ij,ij->i", centroid[a] - centroid[b], normal[b])
            b_in_a = np.einsum("ij,ij->i", centroid[b] - centroid[a], normal[a])
            smooth = np.einsum("ij,ij->i", normal[a], normal[b]) >= np.cos(
                np.radians(self.smooth_angle))
            curved = np.zeros(n, dtype=bool)
            curved[a[smooth]] = curved[b[smooth]] = True
            convex = (curved[a] | curved[b]
                      | (np.maximum(a_in_b, b_in_a) <= self.concave_tol))
            root = _union(root, a[convex], b[convex])
            cut = np.zeros(n, dtype=bool)  # groups with a concave edge to another group
            cut[root[a[~convex]]] = cut[root[b[~convex]]] = True
            faced = np.zeros(n, dtype=bool)  # groups holding a face (a patch not curved)
            faced[root[~curved]] = True
            cut |= faced  # boxes that merely touch are objects apart
        else:
            cut = np.ones(n, dtype=bool)
        seeds = np.where(patches >= 0, root[np.maximum(patches, 0)], NONE)
        sizes = np.bincount(seeds[seeds >= 0], minlength=n)
        seeds[(seeds >= 0) & (sizes[np.maximum(seeds, 0)] < self.min_group)] = NONE
        # only a concave edge separates objects: a group that has none (its patches just
        # did not meet the others', as a pot's inside and outside across its rim) is no
        # object of its own and goes to the groups around it
        seeds[(seeds >= 0) & ~cut[np.maximum(seeds, 0)]] = NONE
        groups = _flood(pts, seeds.astype(np.int64), clusters.astype(np.int64), self.gap)
        # pixels the flood did not reach (edge noise cut off by depth steps) go to the
        # largest group of their cluster, or form one when the cluster has no group
        out = np.where(clusters >= 0, groups, NONE)
        left = (clusters >= 0) & (groups < 0)
        if left.any():
            reached = groups >= 0
            key = clusters[reached].astype(np.int64) * (n + 1) + groups[reached]
            keys, counts = np.unique(key, return_counts=True)
            order = np.lexsort((-counts, keys // (n + 1)))
            first = np.unique(keys[order] // (n + 1), return_index=True)
            largest = np.full(int(clusters.max()) + 1, NONE, dtype=np.int64)
            largest[first[0]] = keys[order][first[1]] % (n + 1)
            fill = largest[clusters[left]]
            out[left] = np.where(fill >= 0, fill, n + clusters[left])
        return _compact(out)

    def patches(self, grid: np.ndarray, plane_labels: np.ndarray,
                clusters: np.ndarray) -> np.ndarray:
        """Patch id per pixel (H, W), -1 for none: planar regions and curved components
        inside each cluster, at least ``min_patch`` pixels each."""
        inside = clusters >= 0
        # a plane region cut by two clusters is two patches
        planar = np.where(inside & (plane_labels >= 0),
                          plane_labels.astype(np.int64) * (int(clusters.max()) + 1)
                          + clusters, NONE)
        rest = inside & (plane_labels < 0)
        if self.erode > 0:
            rest = ndimage.binary_erosion(rest, iterations=self.erode)
        curved, _ = ndimage.label(rest)
        offset = int(planar.max(initial=-1)) + 1
        ids = np.where(curved > 0, curved.astype(np.int64) - 1 + offset, planar)
        flat = ids.reshape(-1)
        valid = flat >= 0
        uniq, inverse, counts = np.unique(flat[valid], return_inverse=True,
                                          return_counts=True)
        keep = counts >= self.min_patch
        new = np.full(len(uniq), NONE, dtype=np.int64)
        new[keep] = np.arange(int(keep.sum()))
        out = np.full(flat.shape, NONE, dtype=np.int64)
        out[valid] = new[inverse]
        return out.reshape(clusters.shape)


def _patch_planes(points: np.ndarray, patches: np.ndarray, n: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and unit normal (towards the sensor) of each patch, by PCA."""
    valid = patches >= 0
    idx, pts = patches[valid], points[valid]
    count = np.bincount(idx, minlength=n).astype(float)
    centroid = np.stack([np.bincount(idx, pts[:, k], n) for k in range(3)], 1) / count[:, None]
    d = pts - centroid[idx]
    cov = np.empty((n, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.bincount(idx, d[:, i] * d[:, j], n)
    _, vectors = np.linalg.eigh(cov)
    normal = vectors[:, :, 0]
    flip = np.einsum("ij,ij->i", normal, centroid) > 0  # towards the sensor at the origin
    normal[flip] *= -1
    return centroid, normal


@numba.njit(cache=True)
def _contacts(pts: np.ndarray, patches: np.ndarray, reach: int, gap: float) -> np.ndarray:
    """(K, 2) patch pairs (smaller id first), one row per contact ray: from each patch
    pixel right and down over at most ``reach`` non-patch pixels into another patch
    whose pixel lies within ``gap`` in 3D."""
    h, w = patches.shape
    out = np.empty((2 * h * w // 4 + 16, 2), dtype=np.int64)
    k = 0
    gap2 = gap * gap
    for v in range(h):
        for u in range(w):
            a = patches[v, u]
            if a < 0:
                continue
            for direction in range(2):
                for step in range(1, reach + 2):
                    vv = v + step * direction
                    uu = u + step * (1 - direction)
                    if vv >= h or uu >= w:
                        break
                    b = patches[vv, uu]
                    if b < 0:
                        continue
                    if b != a:
                        dx = pts[v, u, 0] - pts[vv, uu, 0]
                        dy = pts[v, u, 1] - pts[vv, uu, 1]
                        dz = pts[v, u, 2] - pts[vv, uu, 2]
                        if dx * dx + dy * dy + dz * dz < gap2:
                            if k == len(out):
                                bigger = np.empty((2 * len(out), 2), dtype=np.int64)
                                bigger[:k] = out[:k]
                                out = bigger
                            out[k, 0] = min(a, b)
                            out[k, 1] = max(a, b)
                            k += 1
                    break
    return out[:k]


@numba.njit(cache=True)
def _flood(pts: np.ndarray, seeds: np.ndarray, clusters: np.ndarray, gap: float
           ) -> np.ndarray:
    """Multi-source breadth-first fill of each cluster's pixels from the seeded ones
    (4-neighbours, same cluster, 3D step below ``gap``); unreached pixels stay -1."""
    h, w = seeds.shape
    out = seeds.copy()
    queue = np.empty(h * w, dtype=np.int64)
    head = tail = 0
    for i in range(h * w):
        if out.flat[i] >= 0:
            queue[tail] = i
            tail += 1
    gap2 = gap * gap
    while head < tail:
        i = queue[head]
        head += 1
        v, u = i // w, i % w
        for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            vv, uu = v + dv, u + du
            if vv < 0 or uu < 0 or vv >= h or uu >= w:
                continue
            if out[vv, uu] >= 0 or clusters[vv, uu] != clusters[v, u]:
                continue
            dx = pts[v, u, 0] - pts[vv, uu, 0]
            dy = pts[v, u, 1] - pts[vv, uu, 1]
            dz = pts[v, u, 2] - pts[vv, uu, 2]
            if dx * dx + dy * dy + dz * dz < gap2:
                out[vv, uu] = out[v, u]
                queue[tail] = vv * w + uu
                tail += 1
    return out


def _union(root: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected components of the graph with edges (a, b): each node's smallest member."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(root)
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    return comp.astype(np.int64)


def _compact(ids: np.ndarray) -> np.ndarray:
    """Renumber the non-negative ids 0, 1, ... in order of first appearance."""
    flat = ids.reshape(-1)
    valid = flat >= 0
    _, first, inverse = np.unique(flat[valid], return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))
    out = np.full(flat.shape, NONE, dtype=np.int64)
    out[valid] = rank[inverse]
    return out.reshape(ids.shape)


def join_occluded(grid: np.ndarray, plane_labels: np.ndarray, parts: list[np.ndarray],
                  min_patch: int = 120, angle: float = 10.0, distance: float = 0.015,
                  nearer: float = 0.02, min_nearer: float = 0.8) -> list[list[int]]:
    """Groups of parts (flat pixel indices each) that are one object cut in two by an
    occluder: two parts join when a planar patch of one and a planar patch of the other
    lie on one plane (normals within ``angle`` degrees, each centroid within
    ``distance`` of the other's plane) and the image line between the parts' centres
    crosses, outside both parts, only pixels nearer to the sensor than both by
    ``nearer`` metres (at least ``min_nearer`` of them, and at least one).

    The box behind a bottle shows a left and a right part; no clustering can join
    them (the bottle is between), but their front faces are one plane and what lies
    between them is the bottle, in front.
    """
    h, w = plane_labels.shape
    flat_pts = np.ascontiguousarray(grid, dtype=np.float64).reshape(-1, 3)
    labels = plane_labels.reshape(-1)
    owner = np.full(h * w, NONE, dtype=np.int64)
    for k, idx in enumerate(parts):
        owner[idx] = k
    # one (part, plane) face per planar patch of each part, all fitted in one pass
    pixels = np.flatnonzero((owner >= 0) & (labels >= 0))
    key = owner[pixels] * (int(labels.max(initial=0)) + 1) + labels[pixels]
    keys, face_of, counts = np.unique(key, return_inverse=True, return_counts=True)
    centroid, normal = _patch_planes(flat_pts[pixels], face_of.astype(np.int64), len(keys))
    big = np.flatnonzero(counts >= min_patch)
    faces = [(int(keys[f] // (int(labels.max(initial=0)) + 1)), centroid[f], normal[f])
             for f in big]
    centre = [np.divmod(idx, w) for idx in parts]
    centre_px = [(float(np.mean(r)), float(np.mean(c))) for r, c in centre]
    depth = [float(np.median(flat_pts[idx, 2])) for idx in parts]
    cos_angle = np.cos(np.radians(angle))
    links = set()
    for i, (ka, ca, na) in enumerate(faces):
        for kb, cb, nb in faces[i + 1:]:
            if ka == kb or (min(ka, kb), max(ka, kb)) in links:
                continue
            if na @ nb < cos_angle or abs((cb - ca) @ na) > distance or abs(
                    (ca - cb) @ nb) > distance:
                continue
            if _occluded_between(flat_pts, owner, w, centre_px[ka], centre_px[kb], ka, kb,
                                 min(depth[ka], depth[kb]) - nearer, min_nearer):
                links.add((min(ka, kb), max(ka, kb)))
    root = _union(np.arange(len(parts)), np.array([a for a, _ in links], np.int64),
                  np.array([b for _, b in links], np.int64))
    groups: dict[int, list[int]] = {}
    for k, r in enumerate(root):
        groups.setdefault(int(r), []).append(k)
    return list(groups.values())


def _occluded_between(flat_pts: np.ndarray, owner: np.ndarray, w: int,
                      a: tuple[float, float], b: tuple[float, float], ka: int, kb: int,
                      limit: float, min_nearer: float) -> bool:
    """Whether the pixels on the image line from ``a`` to ``b`` (row, column) outside
    parts ``ka`` and ``kb`` are (mostly) nearer than ``limit`` in depth."""
    steps = int(max(abs(a[0] - b[0]), abs(a[1] - b[1]))) + 1
    rows = np.rint(np.linspace(a[0], b[0], steps)).astype(np.int64)
    cols = np.rint(np.linspace(a[1], b[1], steps)).astype(np.int64)
    idx = rows * w + cols
    own = owner[idx]
    between = idx[(own != ka) & (own != kb)]
    z = flat_pts[between, 2]
    z = z[np.isfinite(z)]
    if len(z) == 0:
        return False
    return bool(np.mean(z < limit) >= min_nearer)
