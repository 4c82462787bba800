"""The labelling web app: a FastAPI server over one scenes folder and one dataset file.

The page (``static/``) asks for a scene's region map and pictures, keeps the selection
itself, and sends each change as an operation (add / remove / replace an example). The
server owns everything that must be right: which files may be read (only scenes inside
the scenes folder), the plane numbers (its own segmentation, with the dataset's
parameters), and the dataset file (re-read and changed under a lock, saved atomically).
"""

from __future__ import annotations

import contextlib
from collections import Counter
from pathlib import Path
from typing import Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field

from objcat.errors import InputError
from objcat.label.guard import RequestGuard
from objcat.label.paths import RefusedPath, list_scenes, relative_to_root, resolve_scene
from objcat.label.scenes import SceneCache, Segmenter
from objcat.label.store import (
    Conflict,
    DatasetStore,
    add_example,
    find_scene,
    make_example,
    remove_example,
    replace_example,
    scene_entry,
)
from objcat.relational.examples import ExampleSet, scene_path

STATIC = Path(__file__).parent / "static"


class Operation(BaseModel):
    """One change to the dataset, as the page sends it."""

    op: Literal["add", "remove", "replace"]
    id: str | None = None            # remove / replace: the example to drop
    path: str | None = None          # add / replace: scene path inside the scenes folder
    cls: str | None = Field(default=None, alias="class")
    planes: list[int] | None = None
    source: str = "user"


def _real_segmenter(cloud, params, scene):
    from objcat.segment import segment_planes  # lazy: the app imports without it

    return segment_planes(cloud, params, scene)


class LabelApp:
    """State behind the routes: scenes folder, dataset store, scene cache."""

    def __init__(self, scenes_dir: Path, dataset: Path, segmenter: Segmenter, params,
                 params_dict: dict, disk_cache: bool = True):
        self.root = Path(scenes_dir).resolve()
        self.store = DatasetStore(dataset)
        self.params_dict = params_dict
        folder = self.store.path.with_name(f".{self.store.path.stem}.segcache")
        self.cache = SceneCache(segmenter, params, repr(sorted(params_dict.items())),
                                folder if disk_cache else None)

    def scene_file(self, path: str) -> Path:
        return resolve_scene(self.root, path)

    def state(self, examples: ExampleSet, revision: str) -> dict:
        paths = {s.key: relative_to_root(self.root, scene_path(self.store.path, s))
                 for s in examples.scenes}
        return {"revision": revision,
                "examples": [e.to_dict() | {"path": paths[e.scene]}
                             for e in examples.examples],
                "counts": dict(sorted(Counter(e.cls for e in examples.examples).items()))}

    def with_params(self, examples: ExampleSet) -> ExampleSet:
        """Record the segmentation parameters so `objcat learn` reproduces the numbers."""
        if examples.segmentation:
            return examples
        return ExampleSet(examples.scenes, examples.examples, dict(self.params_dict))

    def checked_file(self, op: Operation) -> Path | None:
        """The scene of an add/replace, its planes checked against the segmentation (done
        before taking the dataset lock: segmenting a new scene may take seconds)."""
        if op.op == "remove":
            return None
        if op.path is None or op.cls is None or op.planes is None:
            raise InputError("operation", f"{op.op} needs path, class and planes")
        file = self.scene_file(op.path)
        known = {r["index"] for r in self.cache.get(file).regions}
        unknown = sorted(set(op.planes) - known)
        if unknown:
            raise InputError(op.path, f"no planes {unknown} in this segmentation")
        return file

    def apply(self, op: Operation) -> dict:
        """Apply one operation to the dataset as it is on disk now."""
        file = self.checked_file(op)
        made: list[dict] = []

        def change(examples: ExampleSet) -> ExampleSet:
            examples = self.with_params(examples)
            if file is None:
                return remove_example(examples, op.id or "")
            examples, scene = scene_entry(examples, self.store.path, file)
            example = make_example(scene.key, op.cls, op.planes, op.source)
            made.append(example.to_dict())
            if op.op == "add":
                return add_example(examples, example)
            return replace_example(examples, op.id or "", example)

        state = self.state(*self.store.apply(change))
        return state | {"example": made[-1] if made else None}


def create_app(scenes_dir: str | Path, dataset: str | Path, *,
               segmenter: Segmenter | None = None, params=None, params_dict: dict | None = None,
               disk_cache: bool = True, allowed_hosts: list[str] | None = None) -> FastAPI:
    """The app; ``segmenter(cloud, params, scene_number)`` defaults to objcat.segment's.

    ``allowed_hosts`` are the Host headers served (default: the loopback names), so a web
    page elsewhere cannot reach the dataset through DNS rebinding.
    """
    if not Path(scenes_dir).is_dir():
        raise InputError(scenes_dir, "not a folder")
    if params is None:
        from objcat.label.settings import segmentation_settings

        stored = DatasetStore(dataset).read()[0] if Path(dataset).exists() else ExampleSet()
        params, params_dict = segmentation_settings(stored.segmentation)
    label = LabelApp(Path(scenes_dir), Path(dataset), segmenter or _real_segmenter, params,
                     params_dict or {}, disk_cache)

    @contextlib.asynccontextmanager
    async def lifespan(_: FastAPI):
        yield
        label.cache.close()

    app = FastAPI(title="objcat label", docs_url=None, redoc_url=None, openapi_url=None,
                  lifespan=lifespan)
    app.state.label = label
    app.add_middleware(GZipMiddleware, minimum_size=1000)
    app.add_middleware(RequestGuard,
                       allowed_hosts=allowed_hosts or ["127.0.0.1", "localhost", "::1"])
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    def error(status: int):
        async def handler(_: Request, exc: InputError) -> JSONResponse:
            return JSONResponse({"error": str(exc)}, status_code=status)
        return handler

    async def invalid_request(_: Request, exc: RequestValidationError) -> JSONResponse:
        """422 naming the fields at fault; FastAPI's own reply echoes the input, and an
        input of NaN then fails to encode as JSON (a 500)."""
        where = "; ".join(f"{'.'.join(map(str, e.get('loc', ())))}: {e.get('msg')}"
                          for e in exc.errors())
        return JSONResponse({"error": f"invalid request ({where})"}, status_code=422)

    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_exception_handler(RefusedPath, error(403))
    app.add_exception_handler(Conflict, error(409))
    app.add_exception_handler(InputError, error(400))

    @app.get("/")
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/api/state")
    def state() -> dict:
        examples, revision = label.store.read()
        return {"scenes_dir": str(label.root), "dataset": str(label.store.path),
                "scenes": list_scenes(label.root), "segmentation": label.params_dict,
                **label.state(examples, revision)}

    @app.get("/api/dataset")
    def dataset_state(since: str | None = None) -> dict:
        revision = label.store.revision()
        if since == revision:
            return {"revision": revision, "unchanged": True}
        return label.state(*label.store.read())

    @app.get("/api/scene")
    def scene(path: str) -> dict:
        file = label.scene_file(path)
        examples, _ = label.store.read()
        entry = find_scene(examples, label.store.path, file)
        view = label.cache.get(file, entry.number if entry else len(examples.scenes))
        scenes = list_scenes(label.root)
        if path in scenes and scenes.index(path) + 1 < len(scenes):
            label.cache.prefetch(label.scene_file(scenes[scenes.index(path) + 1]))
        return {"path": path, "key": entry.key if entry else None, **view.meta()}

    @app.get("/api/scene/regions")
    def regions(path: str) -> Response:
        """Region number per pixel, int16 little-endian, row-major (-1 = no plane)."""
        view = label.cache.get(label.scene_file(path))
        height, width = view.shape
        return Response(view.labels.astype("<i2").tobytes(),
                        media_type="application/octet-stream",
                        headers={"X-Width": str(width), "X-Height": str(height)})

    @app.get("/api/scene/segmentation.png")
    def segmentation_png(path: str) -> Response:
        return Response(label.cache.get(label.scene_file(path)).segmentation_png,
                        media_type="image/png")

    @app.get("/api/scene/photo.jpg")
    def photo(path: str) -> Response:
        view = label.cache.get(label.scene_file(path))
        if view.photo_jpeg is None:
            return JSONResponse({"error": f"{path}: this scan has no colour image"}, 404)
        return Response(view.photo_jpeg, media_type="image/jpeg")

    @app.post("/api/op")
    def operation(op: Operation) -> dict:
        return label.apply(op)

    return app
