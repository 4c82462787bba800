"""Reading and writing point clouds, meshes and datasets."""

from typing import TYPE_CHECKING

from objcat.lazy import lazy_exports

if TYPE_CHECKING:
    from objcat.io.clouds import read_cloud, write_cloud
    from objcat.io.meshes import read_mesh, write_mesh
    from objcat.io.pcd import read_pcd, write_pcd
    from objcat.io.ply import read_ply, write_ply

__all__ = ["read_cloud", "read_mesh", "read_pcd", "read_ply", "write_cloud", "write_mesh",
           "write_pcd", "write_ply"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "read_cloud": "objcat.io.clouds",
    "write_cloud": "objcat.io.clouds",
    "read_mesh": "objcat.io.meshes",
    "write_mesh": "objcat.io.meshes",
    "read_pcd": "objcat.io.pcd",
    "write_pcd": "objcat.io.pcd",
    "read_ply": "objcat.io.ply",
    "write_ply": "objcat.io.ply",
})
