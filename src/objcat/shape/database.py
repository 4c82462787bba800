"""The model database: one SQLite file of classes, models, views and their descriptors.

Tables: ``meta`` (descriptor name and settings, sensor, view geometry, seed: a database
is one consistent set of descriptors), ``classes`` (size range from the class table),
``models`` (name, class, source, real-world bounding box), ``views`` (viewpoint, point
count, the view's principal extents for the size prior, and the descriptor as a float32
blob).

Builds are incremental and resumable: a model is written with all its views in one
transaction, and a build skips the models already present, so adding a class renders
only that class, and a build killed at any moment keeps every model it finished (SQLite's
journal makes each commit atomic). The descriptors are computed by
:func:`model_views`, which takes and returns small values, so a build can fan out over an
:class:`objcat.parallel.Executor` while this process alone writes the file.
"""

from __future__ import annotations

import json
import sqlite3
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from objcat.errors import InputError
from objcat.shape.calibration import META_KEY, Calibration
from objcat.shape.classes import ClassTable
from objcat.shape.descriptors import default_settings, describe
from objcat.shape.knn import principal_extents
from objcat.shape.sources import ModelEntry, prepare
from objcat.shape.views import ViewParams, render_views

SCHEMA_VERSION = 1
MIN_VIEW_POINTS = 50

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS classes (
    name TEXT PRIMARY KEY, size_min TEXT NOT NULL, size_max TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS models (
    id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
    class TEXT NOT NULL REFERENCES classes(name), source TEXT NOT NULL,
    extent_x REAL NOT NULL, extent_y REAL NOT NULL, extent_z REAL NOT NULL);
CREATE TABLE IF NOT EXISTS views (
    model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
    view INTEGER NOT NULL, azimuth REAL NOT NULL, elevation REAL NOT NULL,
    distance REAL NOT NULL, focal REAL NOT NULL, points INTEGER NOT NULL,
    extent_a REAL NOT NULL, extent_b REAL NOT NULL, extent_c REAL NOT NULL,
    descriptor BLOB NOT NULL, PRIMARY KEY (model_id, view));
"""


@dataclass(frozen=True)
class BuildConfig:
    """Everything that decides a database's descriptors; stored in ``meta``."""

    descriptor: str = "sh"
    sensor: str = "kinect"
    seed: int = 0
    views: ViewParams = ViewParams()
    settings: dict | None = None

    def resolved(self) -> BuildConfig:
        settings = default_settings(self.descriptor) if self.settings is None else self.settings
        return BuildConfig(self.descriptor, self.sensor, self.seed, self.views, settings)

    def to_meta(self) -> dict[str, str]:
        views = self.views.to_dict()
        return {"schema": str(SCHEMA_VERSION), "descriptor": self.descriptor,
                "settings": json.dumps(self.settings, sort_keys=True),
                "sensor": self.sensor, "seed": str(self.seed),
                "views": json.dumps(views, sort_keys=True)}

    @classmethod
    def from_meta(cls, meta: dict[str, str]) -> BuildConfig:
        return cls(meta["descriptor"], meta["sensor"], int(meta["seed"]),
                   ViewParams.from_dict(json.loads(meta["views"])),
                   json.loads(meta["settings"]))


@dataclass(frozen=True, eq=False)
class ModelViews:
    """A finished model, ready to store: what :func:`model_views` returns."""

    name: str
    class_name: str
    source: str
    extent: tuple[float, float, float]
    views: list[StoredView]


@dataclass(frozen=True, eq=False)
class StoredView:
    index: int
    azimuth: float
    elevation: float
    distance: float
    focal: float
    points: int
    extents: tuple[float, float, float]
    descriptor: np.ndarray


@dataclass(frozen=True)
class UnreadableModel:
    """A model file that could not be read: skipped by :func:`build`, with the reason
    (a plain value, so that it travels back from a worker process)."""

    name: str
    problem: str


def model_views(entry: ModelEntry, table: ClassTable, config: BuildConfig
                ) -> ModelViews | UnreadableModel:
    """Prepare one model, render its views and describe each (runs in a worker).

    Noise and ESF sampling are seeded by (build seed, model name, view), so a model's
    views do not depend on which other models are in the build or where it ran."""
    from objcat.sensors.presets import get_sensor

    try:
        mesh = prepare(entry, table)
    except InputError as exc:  # one damaged file in a folder of models
        return UnreadableModel(entry.name, str(exc))
    key = zlib.crc32(entry.name.encode())
    view_seed = int(np.random.SeedSequence([config.seed, key]).generate_state(1)[0])
    rendered = render_views(mesh, get_sensor(config.sensor), config.views, seed=view_seed)
    views = []
    for view in rendered:
        if len(view.points) < MIN_VIEW_POINTS:
            continue
        descriptor = describe(view.points, config.descriptor, config.settings,
                              seed=[config.seed, key, view.index])
        extents = tuple(float(e) for e in principal_extents(view.points))
        views.append(StoredView(view.index, view.azimuth, view.elevation, view.distance,
                                view.focal, len(view.points), extents, descriptor))
    extent = tuple(float(e) for e in mesh.extent)
    return ModelViews(entry.name, entry.class_name, entry.source, extent, views)


class ModelDatabase:
    """An open database file. ``ModelDatabase.open(path)`` for an existing one;
    ``ModelDatabase.create(path, config)`` creates or reopens one built the same way."""

    def __init__(self, path: Path, connection: sqlite3.Connection):
        self.path = path
        self._db = connection
        self._matrix_cache: tuple[int, Any] | None = None

    # ------------------------------------------------------------- opening
    @classmethod
    def open(cls, path: str | Path) -> ModelDatabase:
        path = Path(path)
        if not path.is_file():
            raise InputError(path, "no such model database")
        connection = _connect(path)
        try:
            tables = {r[0] for r in connection.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
        except sqlite3.DatabaseError as exc:
            raise InputError(path, f"not a model database ({exc})") from None
        if not {"meta", "models", "views", "classes"} <= tables:
            raise InputError(path, "not a model database (tables missing)")
        return cls(path, connection)

    @classmethod
    def create(cls, path: str | Path, config: BuildConfig) -> ModelDatabase:
        path = Path(path)
        config = config.resolved()
        path.parent.mkdir(parents=True, exist_ok=True)
        db = cls.open(path) if path.exists() else cls(path, _connect(path))
        with db._db:
            db._db.executescript(_SCHEMA)
            stored = db.meta()
            wanted = config.to_meta()
            if not stored:
                db._db.executemany("INSERT INTO meta VALUES (?, ?)", sorted(wanted.items()))
            else:
                differ = [k for k in wanted if stored.get(k) != wanted[k]]
                if differ:
                    raise InputError(path, "was built with other settings ("
                                     + "; ".join(f"{k}: {stored.get(k)} here, {wanted[k]} asked"
                                                 for k in differ)
                                     + "); use another --out file")
        return db

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ModelDatabase:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------- reading
    def meta(self) -> dict[str, str]:
        try:
            return dict(self._db.execute("SELECT key, value FROM meta"))
        except sqlite3.OperationalError:
            return {}

    @property
    def config(self) -> BuildConfig:
        return BuildConfig.from_meta(self.meta())

    def calibration(self) -> Calibration | None:
        """The stored score calibration (``objcat models calibrate``), or None."""
        text = self.meta().get(META_KEY)
        if text is None:
            return None
        try:
            data = json.loads(text)
        except json.JSONDecodeError:
            raise InputError(self.path, "has a corrupt calibration entry") from None
        return Calibration.from_dict(data, str(self.path))

    def stacker(self):
        """The scene stacker fitted on simulated scene candidates (``objcat models
        calibrate --scenes``), or None."""
        from objcat.shape.stacking import STACKER_KEY, Stacker

        text = self.meta().get(STACKER_KEY)
        return None if text is None else Stacker.loads(text, str(self.path))

    def set_meta(self, key: str, value: str) -> None:
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    def model_boxes(self) -> dict[str, np.ndarray]:
        """Model name -> its upright box [length, width, height] (metres)."""
        return {name: np.array([max(x, y), min(x, y), z]) for name, x, y, z in
                self._db.execute("SELECT name, extent_x, extent_y, extent_z FROM models")}

    def model_names(self) -> set[str]:
        return {r[0] for r in self._db.execute("SELECT name FROM models")}

    def class_sizes(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Class -> (size_min, size_max), [width, depth, height] metres."""
        return {name: (np.array(json.loads(lo)), np.array(json.loads(hi)))
                for name, lo, hi in self._db.execute("SELECT * FROM classes ORDER BY name")}

    def summary(self) -> list[dict]:
        """Per class: models, views, and the real-world extents of its models."""
        rows = self._db.execute("""
            SELECT m.class, COUNT(DISTINCT m.id), COUNT(v.view),
                   MIN(m.extent_z), MAX(m.extent_z),
                   MAX(MAX(m.extent_x, m.extent_y)), MAX(MIN(m.extent_x, m.extent_y))
            FROM models m LEFT JOIN views v ON v.model_id = m.id
            GROUP BY m.class ORDER BY m.class""")
        return [{"class": c, "models": nm, "views": nv, "height_min": hmin,
                 "height_max": hmax, "width_max": wmax, "depth_max": dmax}
                for c, nm, nv, hmin, hmax, wmax, dmax in rows]

    def view_table(self) -> ViewTable:
        """Every view's descriptor as one matrix with its labels, cached until the file
        changes (``PRAGMA data_version`` notices other writers too)."""
        version = self._db.execute("PRAGMA data_version").fetchone()[0]
        count = self._db.execute("SELECT COUNT(*) FROM views").fetchone()[0]
        if self._matrix_cache is not None and self._matrix_cache[0] == (version, count):
            return self._matrix_cache[1]
        rows = self._db.execute("""
            SELECT m.name, m.class, v.view, v.extent_a, v.extent_b, v.extent_c, v.descriptor
            FROM views v
            JOIN models m ON m.id = v.model_id ORDER BY m.class, m.name, v.view""").fetchall()
        if not rows:
            raise InputError(self.path, "has no views yet; build it first")
        models = np.array([r[0] for r in rows])
        classes = np.array([r[1] for r in rows])
        views = np.array([r[2] for r in rows], dtype=np.int32)
        extents = np.array([r[3:6] for r in rows], dtype=np.float64)
        matrix = np.stack([np.frombuffer(r[6], dtype=np.float32) for r in rows])
        table = ViewTable(matrix, classes, models, views, extents)
        self._matrix_cache = ((version, count), table)
        return table

    # ------------------------------------------------------------- writing
    def add_classes(self, table: ClassTable, names: Sequence[str]) -> None:
        with self._db:
            for name in names:
                size = table[name]
                self._db.execute("INSERT OR REPLACE INTO classes VALUES (?, ?, ?)",
                                 (name, json.dumps(list(size.size_min)),
                                  json.dumps(list(size.size_max))))

    def add_model(self, model: ModelViews) -> None:
        """Store a model and all its views in one transaction (all or nothing)."""
        with self._db:
            cursor = self._db.execute(
                "INSERT INTO models (name, class, source, extent_x, extent_y, extent_z) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (model.name, model.class_name, model.source, *model.extent))
            model_id = cursor.lastrowid
            self._db.executemany(
                "INSERT INTO views VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(model_id, v.index, v.azimuth, v.elevation, v.distance, v.focal, v.points,
                  *v.extents, np.asarray(v.descriptor, np.float32).tobytes())
                 for v in model.views])


@dataclass(frozen=True, eq=False)
class ViewTable:
    """All views: descriptors (n, d) float32 and per-row class, model name, view index and
    principal extents (n, 3)."""

    descriptors: np.ndarray
    classes: np.ndarray
    models: np.ndarray
    views: np.ndarray
    extents: np.ndarray


def _connect(path: Path) -> sqlite3.Connection:
    try:
        connection = sqlite3.connect(path)
        connection.execute("PRAGMA foreign_keys = ON")
    except sqlite3.DatabaseError as exc:
        raise InputError(path, f"not a model database ({exc})") from None
    return connection


def build(path: str | Path, entries: Sequence[ModelEntry], table: ClassTable,
          config: BuildConfig = BuildConfig(), executor=None
          ) -> Iterator[ModelViews | UnreadableModel]:
    """Add the models not yet in the database at ``path``; yields each as it is stored,
    and each model whose file cannot be read as an :class:`UnreadableModel` (not stored:
    the build goes on without it, and a later build tries it again).

    ``executor`` (an entered :class:`objcat.parallel.Executor`) spreads the rendering
    over processes; results arrive in input order, so the file's rows come out the same
    whatever ran the build."""
    from objcat.parallel import Executor

    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        raise InputError("models", "two models have the same name")
    with ModelDatabase.create(path, config) as db:
        config = db.config
        db.add_classes(table, sorted({e.class_name for e in entries}))
        todo = [e for e in entries if e.name not in db.model_names()]
        runner = executor if executor is not None else Executor()
        for model in runner.imap(model_views, todo, table, config, desc="models"):
            if not isinstance(model, UnreadableModel):
                db.add_model(model)
            yield model
