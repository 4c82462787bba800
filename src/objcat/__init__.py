"""objcat: recognise object classes from depth sensors.

Two published systems joined in one library: plane-based relational categorisation
(Farid & Sammut 2014) and classification from CAD models with the spherical harmonic
descriptor (Wohlkinger & Vincze 2010). See docs/ and ../shared/DESIGN.md.
"""

__version__ = "0.1.0"

# Importing objcat changes nothing in the process: the process-wide settings (numba's
# threads, LLVM options, Dask's) are made by objcat.runtime.configure(), which the CLI,
# the Dask workers, the tests and the benchmarks call.

from typing import TYPE_CHECKING  # noqa: E402

from objcat.errors import InputError, ObjcatError  # noqa: E402
from objcat.lazy import lazy_exports  # noqa: E402

if TYPE_CHECKING:
    from objcat.cloud import Cloud

__all__ = ["Cloud", "InputError", "ObjcatError", "__version__"]

__getattr__, __dir__ = lazy_exports(__name__, {"Cloud": "objcat.cloud"})
